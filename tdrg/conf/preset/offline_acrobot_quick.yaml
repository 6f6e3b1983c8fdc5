# @package _global_
# Quick Acrobot: as quick Mountain Car. Measured so far: no TD advantage at this scale
# (see docs/presets.md); run scale=paper on a GPU for the paper's comparison.
env:
  obs_scale: true
scale:
  note: "obs scaled, 64-128-128, lr 1e-3 x 0.75 every 1000, 2000 steps; shows NO TD advantage (docs/presets.md)"
train:
  steps: 2000
  lr: 1.0e-3
  lr_decay: 0.75
  lr_decay_every: 1000
  hidden: [64, 128, 128]
  log_every: 20
eval:
  every: 100
