# @package _global_
# The paper's online Cart Pole: mini-batch 1024, buffer 50000, epsilon 0.2 (20 trials).
# Unspecified there (our choice): the offline schedule, 50000 steps, lr 1e-5 x 0.75 every 3000.
scale:
  note: "paper: batch 1024, buffer 50000; lr, steps and decay from the offline setting"
setting:
  batch_size: 1024
  buffer_size: 50000
train:
  steps: 50000
  lr: 1.0e-5
  lr_decay: 0.75
  lr_decay_every: 3000
  hidden: [512, 1024, 1024]
  log_every: 200
eval:
  every: 1000
