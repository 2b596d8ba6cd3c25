# Logitech Extreme 3D Pro, the participants' joystick (docs/control.md).
# Raw indices as SDL2 / pygame report them on Linux: axis 0 stick x (right +), axis 1 stick y
# (forward -), axis 2 twist (clockwise +), axis 3 throttle (forward -); button index = printed
# number - 1 (0 trigger, 1 thumb button, 2-5 stick head, 6-11 base).
# "button 2 switches mode" is read as pygame index 2 (printed 3, on the stick head): printed 2 is the
# thumb button, which opens the gripper (our reading).
name: extreme3d
description: Logitech Extreme 3D Pro flight stick (participants)
axes:
  x: {axis: 0, dead_zone: 0.05}
  y: {axis: 1, invert: true, dead_zone: 0.05}
  twist: {axis: 2, dead_zone: 0.05}
  throttle: {axis: 3, invert: true}
buttons:
  gripper_close: 0
  gripper_open: 1
  mode: 2
  assist_toggle: 3
  home: 6
