# @package _global_
# The paper: 30000 full-batch Adam steps, lr 1e-4 x 0.85 every 3000, MLP 512-1024-1024.
scale:
  note: "the paper's hyper-parameters"
train:
  steps: 30000
  lr: 1.0e-4
  lr_decay: 0.85
  lr_decay_every: 3000
  hidden: [512, 1024, 1024]
  log_every: 100
eval:
  every: 500
