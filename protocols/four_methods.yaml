# Stage 1 with four methods: Cartesian, Point-and-Go, HITL-D and HITL-HGD (the same shared control
# law; HITL-HGD's policy sees the segmented task objects and the constraint vector instead of the
# cropped colour cloud, docs/policy.md). Within-subject, single-blind; method order from a balanced
# Latin square of 4 rows (even n: n rows), so recruit a multiple of 4 (12 as the original study).
# Policies: `hitl-study train-all` (hitl_d) and `hitl-study train-all --methods hitl_hgd`.
study: four_methods
description: >
  Cartesian vs Point-and-Go vs HITL-D vs HITL-HGD on the three stage-1 manipulation tasks. 60 s
  familiarization per method, then 3 trials of each task; a 7-point Likert form and NASA-TLX
  after every method x task pair.
methods:
  - controller: cartesian
    label: Cartesian
  - controller: point_and_go
    label: Point-and-Go
  - controller: hitl_d
    label: HITL-D
  - controller: hitl_hgd
    label: HITL-HGD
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
