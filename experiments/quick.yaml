# A small sweep for trying the harness and for the docs (docs/experiments.md): one task, both
# methods, 1 and 3 demonstrations, 3 ID + 3 OOD layouts; 11 min on 2 idle cores with --jobs 2.
#   hitl-study experiment run experiments/quick.yaml --out runs/quick --jobs 2
experiment: quick
tasks:
  - task: pour
methods: [hitl_d, hitl_hgd]
demonstrations:
  counts: [1, 3]
regions:
  id: {trials: 3}
  ood: {trials: 3}
training:
  preset: fast
  steps: 400                # a small budget: ~90 s per policy on one thread
  rotation_augmentation_deg: [0, 0, 30]
evaluator:
  timeout_s: 90
