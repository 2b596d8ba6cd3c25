# Xbox 360 pad, the demonstrator's device (docs/control.md).
# Raw indices as SDL2 / pygame report them with the Linux xpad driver: axes 0/1 left stick x/y
# (up -), 2 left trigger (rest -1), 3/4 right stick x/y (up -), 5 right trigger (rest -1);
# buttons 0 A, 1 B, 2 X, 3 Y, 4 LB, 5 RB, 6 Back, 7 Start, 8 Guide, 9/10 stick clicks.
# Other platforms order them differently: copy this file and pass its path.
name: xbox360
description: Xbox 360 pad (demonstrations)
axes:
  x: {axis: 0, dead_zone: 0.15}
  y: {axis: 1, invert: true, dead_zone: 0.15}
  z:                      # right trigger up, left trigger down
    - {axis: 5, trigger: true, dead_zone: 0.05}
    - {axis: 2, trigger: true, invert: true, dead_zone: 0.05}
  rx: {axis: 3, dead_zone: 0.15}
  ry: {axis: 4, invert: true, dead_zone: 0.15}
  rz:                     # B and Y turn the third rotation axis
    - {button: 1, value: 1.0}
    - {button: 3, value: -1.0}
buttons:
  gripper_open: 4
  gripper_close: 5
  home: 6
  assist_toggle: 7
  mode: 2
