# A small protocol for the demo and the tests: two methods, two tasks, one trial each.
study: quick_demo
description: Two baseline methods on two tasks, one trial each, no familiarization.
methods:
  - controller: cartesian
    label: Cartesian
  - controller: point_and_go
    label: Point-and-Go
tasks:
  - task: screwdriver
    label: Screwdriver
  - task: shape_match
    label: Shape Match
trials_per_block: 1
familiarization_s: 0
trial_timeout_s: 120
block_order: method-major
forms:
  after_block: [likert_teleop, {form: nasa_tlx, options: {weighted: false}}]
counterbalancing:
  scheme: balanced-latin-square
control_hz: 30
