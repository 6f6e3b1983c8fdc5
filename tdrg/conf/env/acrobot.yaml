# @package _global_
# Acrobot: step -1, terminal 0. Dataset: first 10 random-play episodes, seed 190
# (13838 with today's libm; 13771, the paper's, with data.exact_math=true).
env:
  name: acrobot
  gamma: 0.98
data:
  seed: 190
  episodes: 10
