# @package _global_
# Quick Cart Pole: a narrower net with a 100x larger lr and a faster decay, 2000 steps.
# Prototype measurements: TD's greedy reward beat RG's in 10 of 10 trials; RG's V_pT and
# V_T both exceeded 1/(1-0.87) in 8 of 10. See docs/presets.md.
scale:
  note: "64-128-128, lr 1e-3 x 0.75 every 500, 2000 steps (paper: 512-1024-1024, 1e-5, 50000)"
train:
  steps: 2000
  lr: 1.0e-3
  lr_decay: 0.75
  lr_decay_every: 500
  hidden: [64, 128, 128]
  log_every: 20
