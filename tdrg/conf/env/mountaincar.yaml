# @package _global_
# Mountain Car: step -1, terminal +1. Dataset: first 3 random-play episodes, seed 550 (14826).
env:
  name: mountaincar
  gamma: 0.93
data:
  seed: 550
  episodes: 3
