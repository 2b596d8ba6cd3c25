# The thesis' stage-2 sweep (docs/experiments.md): success against the number of demonstrations,
# in and out of distribution, for HITL-D and HITL-HGD, and the object-invariance test.
#   hitl-study experiment run experiments/generalization.yaml --out runs/generalization --jobs 2
# One task of it: add --tasks pour.
experiment: generalization
tasks:
  - task: pour
  - task: scoop
  - task: recycle
  - task: pick_place
    params: {objects: ball_mug}
methods: [hitl_d, hitl_hgd]
demonstrations:
  counts: [1, 3, 7, 10]     # nested: the policy of n uses the first n episodes
  region: id                # recorded in the training workspace
  first_layout: 1000        # layouts 1000, 1001, ...: none of them is an evaluation layout
  frames: 256               # stored frames per episode (train-all's, for both methods)
regions:                    # every policy meets these same layouts
  id: {trials: 10, first_layout: 0}
  ood: {trials: 10, first_layout: 0}
training:
  preset: fast              # the 2-core preset; `thesis` is the thesis' width (docs/policy.md)
  steps: 700                # train-all's schedule (about 170 s per policy here)
  seed: 0
  rotation_augmentation_deg: [0, 0, 30]   # HITL-HGD's rotation simulation (our reading: yaw only)
evaluator:                  # the thesis' author: an expert who translates while the policy orients
  seed: 0
  expert: true
  timeout_s: 120
  familiarization_s: 0
  policy_hz: 3              # the thesis' system ran near 3 Hz
object_invariance:          # one policy trained on ball + mug, evaluated on every variant
  task: {task: pick_place, params: {objects: ball_mug}}
  param: objects
  variants: [ball_mug, apple_basket, tape_box, screwdriver_cylinder]
  demonstrations: 10
  methods: [hitl_hgd]       # the thesis' invariance test is HGD's (centring + rotation simulation)
  region: id                # "in the training workspace"
  trials: 10
