# Stage 1 of the HITL-D user study: within-subject, single-blind, 12 participants,
# method order counterbalanced (3 methods: 6 orders, so recruit a multiple of 6).
study: hitl_d_user_study
description: >
  Cartesian vs Point-and-Go vs HITL-D diffusion-assisted orientation on three manipulation
  tasks. 60 s familiarization per method, then 3 trials of each task; a 7-point Likert form and
  NASA-TLX after every method x task pair.
methods:
  - controller: cartesian
    label: Cartesian
  - controller: point_and_go
    label: Point-and-Go
  - controller: hitl_d
    label: HITL-D
tasks:
  - task: unstack
    label: Unstack Cubes
    seeds: [0, 0, 0]        # the scene is set up the same way for every trial and participant
  - task: screwdriver
    label: Screwdriver
    seeds: [0, 0, 0]
  - task: shape_match
    label: Shape Match
    seeds: [0, 0, 0]
trials_per_block: 3
familiarization_s: 60
trial_timeout_s: 180        # the original logger recorded a failed trial as 180 s
block_order: method-major
forms:
  after_block: [likert_teleop, nasa_tlx]
  after_method: []
counterbalancing:
  scheme: balanced-latin-square
control_hz: 30
