# @package _global_
# Quick Grid World keeps the paper's width and lr (narrower nets never show RG's bad
# regime) and stops at 20000 of the paper's 30000 steps. See docs/presets.md.
scale:
  note: "20000 of the paper's 30000 steps; width, lr and decay as the paper"
train:
  steps: 20000
  lr: 1.0e-4
  lr_decay: 0.85
  lr_decay_every: 3000
  hidden: [512, 1024, 1024]
  log_every: 100
eval:
  every: 500
