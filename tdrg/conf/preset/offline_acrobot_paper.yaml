# @package _global_
# The paper: 50000 full-batch Adam steps, lr 1e-5 x 0.75 every 3000, MLP 512-1024-1024,
# on the paper's dataset (correctly rounded Acrobot math: 13771 samples).
scale:
  note: "the paper's hyper-parameters"
train:
  steps: 50000
  lr: 1.0e-5
  lr_decay: 0.75
  lr_decay_every: 3000
  hidden: [512, 1024, 1024]
  log_every: 200
eval:
  every: 1000
data:
  exact_math: true  # the paper's 13771 samples on any machine (libm: 13838 here, 16260 elsewhere)
