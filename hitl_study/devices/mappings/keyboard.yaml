# Keyboard in the PyBullet GUI window (KeyboardDevice). Key names: single characters or the special
# names up, down, left, right, page_up, page_down, space, return, shift, control, alt, home, end,
# insert, delete, backspace, f1 ... f12. KeyboardDevice switches PyBullet's own single-key shortcuts
# off so that letters are free.
name: keyboard
description: Keyboard in the PyBullet GUI window
axes:
  x: {positive: right, negative: left}
  y: {positive: up, negative: down}
  twist: {positive: [".", page_up], negative: [",", page_down]}
  z: {positive: r, negative: f}
  rx: {positive: l, negative: j}
  ry: {positive: i, negative: k}
  rz: {positive: o, negative: u}
buttons:
  mode: [space, m]
  gripper_open: e
  gripper_close: q
  assist_toggle: a
  home: h
