# @package _global_
# Quick online Grid World: the paper's batch, buffer, lr and width; 5000 gradient steps.
scale:
  note: "5000 of 30000 steps, lr x 0.85 every 1000; batch 16, buffer 30000, lr 5e-4 as the paper"
setting:
  batch_size: 16
  buffer_size: 30000
train:
  steps: 5000
  lr: 5.0e-4
  lr_decay: 0.85
  lr_decay_every: 1000
  hidden: [512, 1024, 1024]
  log_every: 50
eval:
  every: 250
