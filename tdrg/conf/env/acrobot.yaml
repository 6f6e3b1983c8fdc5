# @package _global_
# Acrobot: step -1, terminal 0. Dataset: first 10 random-play episodes, seed 190
# (13771, the paper's, with data.exact_math=true, which scale=paper sets; quick scale uses
# the local libm: 13838 on this project's machine, other sizes elsewhere).
env:
  name: acrobot
  gamma: 0.98
data:
  seed: 190
  episodes: 10
