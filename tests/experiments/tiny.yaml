# The smallest experiment the tests run: one task, both methods, one demonstration, one ID and one
# OOD layout, policies of a few optimiser steps and 4 s trials (~30 s on 2 loaded cores).
experiment: tiny
tasks:
  - task: pour
methods: [hitl_d, hitl_hgd]
demonstrations:
  counts: [1]
  frames: 8
regions:
  id: {trials: 1}
  ood: {trials: 1}
training:
  steps: 3
  overrides:
    hitl_d: &tiny
      n_points: 128
      state_hidden_dim: 32
      encoder: {hidden_dims: [16, 32], out_dim: 32}
      unet: {down_dims: [32, 64], step_embed_dim: 32}
      training: {batch_size: 8, warmup_steps: 1, subsample_steps: 8}
    hitl_hgd: *tiny
evaluator:
  timeout_s: 4
