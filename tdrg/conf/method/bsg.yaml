# @package _global_
# Backward-semi gradient: RG - TD, (0, 1). The paper trains it with its own schedule, lr 1e-6
# x 0.65 every 3000 steps; method comes after the preset in config.yaml, so this wins over it.
method:
  name: bsg
train:
  lr: 1.0e-6
  lr_decay: 0.65
  lr_decay_every: 3000
