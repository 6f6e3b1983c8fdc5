# @package _global_
# Quick online Cart Pole: the paper's batch and buffer, a narrow net, 3000 steps.
scale:
  note: "64-128-128, lr 1e-4 x 0.75 every 1000, 3000 steps; batch 1024, buffer 50000 as the paper"
setting:
  batch_size: 1024
  buffer_size: 50000
train:
  steps: 3000
  lr: 1.0e-4
  lr_decay: 0.75
  lr_decay_every: 1000
  hidden: [64, 128, 128]
  log_every: 50
eval:
  every: 250
