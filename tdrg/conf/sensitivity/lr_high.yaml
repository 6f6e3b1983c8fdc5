# @package _global_
# Three times the paper's lr.
train:
  lr: 3.0e-4
