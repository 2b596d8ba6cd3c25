# A small protocol for the demo and the tests: the three stage-1 methods on two tasks, one trial
# each, no familiarization. HITL-D needs policies/hitl_d_<task>.pt (`hitl-study train-all`).
study: quick_demo
description: Cartesian, Point-and-Go and HITL-D on two tasks, one trial each.
methods:
  - controller: cartesian
    label: Cartesian
  - controller: point_and_go
    label: Point-and-Go
  - controller: hitl_d
    label: HITL-D
    params: {policy_hz: 3}    # policy queries per simulated second (the default: the thesis system's ~3 Hz)
tasks:
  - task: screwdriver
    label: Screwdriver
  - task: shape_match
    label: Shape Match
trials_per_block: 1
familiarization_s: 0
trial_timeout_s: 60
block_order: method-major
forms:
  after_block: [likert_teleop, {form: nasa_tlx, options: {weighted: false}}]
counterbalancing:
  scheme: balanced-latin-square
control_hz: 30
