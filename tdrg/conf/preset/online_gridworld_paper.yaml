# @package _global_
# The paper's online Grid World: mini-batch 16, buffer 30000, epsilon 0.2, lr 5e-4.
# Unspecified there (our choice): 30000 gradient steps, one env step each, lr x 0.85 every 3000.
scale:
  note: "paper: batch 16, buffer 30000, lr 5e-4; steps and decay are our choice"
setting:
  batch_size: 16
  buffer_size: 30000
train:
  steps: 30000
  lr: 5.0e-4
  lr_decay: 0.85
  lr_decay_every: 3000
  hidden: [512, 1024, 1024]
  log_every: 100
eval:
  every: 1000
