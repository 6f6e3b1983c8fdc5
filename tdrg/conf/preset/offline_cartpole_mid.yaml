# @package _global_
# Mid Cart Pole: the quick preset trained ten times longer with the lr annealed to about 1e-5
# (1e-3 x 0.75 every 1400 steps): TD's final loss reaches the paper's ~0.14-0.2 and TD its
# good regime. Chosen on seeds 0-9, confirmed on 50-59 (docs/presets.md).
env:
  obs_scale: true
scale:
  note: "obs scaled, 64-128-128, lr 1e-3 x 0.75 every 1400, 20000 steps (paper: 512-1024-1024, 1e-5, 50000)"
train:
  steps: 20000
  lr: 1.0e-3
  lr_decay: 0.75
  lr_decay_every: 1400
  hidden: [64, 128, 128]
  log_every: 100
eval:
  every: 1000
