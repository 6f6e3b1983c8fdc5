# @package _global_
# Baird's star: not in the paper. The textbook expected update: plain gradient steps (sgd) on
# the 49 equal-weight rows, lr 0.1 held, float64 (TD's weights pass 1e8 in 3000 steps), the
# divergence guard on NaN/inf only so a diverging run is measured, not stopped.
scale:
  note: "10000 sgd steps at lr 0.1 (not in the paper; our choice)"
train:
  steps: 10000
  lr: 0.1
  lr_decay: 1.0
  lr_decay_every: 1000
  optimizer: sgd
  dtype: float64
  hidden: [64, 64]  # model=mlp only (the one-hot run)
  log_every: 50
  max_loss_ratio: 0
eval:
  every: 100
  episodes: 7
  draws: 0
  figures: 0
  value_snapshots: 0
