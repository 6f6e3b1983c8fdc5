# @package _global_
# A third of the paper's lr.
train:
  lr: 3.0e-5
