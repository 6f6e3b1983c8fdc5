# @package _global_
# Quick Cart Pole: a narrower net with a 100x larger lr and a faster decay, 2000 steps, and
# inputs scaled to about [-1, 1] (without it TD diverged in 1 of 10 trials at lr 1e-3, 5e-4
# and 3e-4 alike). See docs/presets.md for what it shows.
env:
  obs_scale: true
scale:
  note: "obs scaled, 64-128-128, lr 1e-3 x 0.75 every 500, 2000 steps (paper: 512-1024-1024, 1e-5, 50000)"
train:
  steps: 2000
  lr: 1.0e-3
  lr_decay: 0.75
  lr_decay_every: 500
  hidden: [64, 128, 128]
  log_every: 20
eval:
  every: 100
