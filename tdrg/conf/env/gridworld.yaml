# @package _global_
# Grid World (the paper's gamma and rewards; layout: the protocol's 3x5 cliff walk).
env:
  name: gridworld
  gamma: 0.95
  encoding: onehot
  layout: [".....", ".....", "STTTG"]
