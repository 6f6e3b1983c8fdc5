# @package _global_
# The paper's 30000 steps (the quick preset stops at 20000).
train:
  steps: 30000
