# @package _global_
# Beyond the paper: semi-gradient TD on Baird's star with a target network refreshed every C
# steps (Zhang, Yao & Whiteson 2021: a frozen target stabilises linear off-policy TD beyond
# some C). On the star's expected update at baird's lr 0.1 the map over one period has spectral
# radius 1.028 at C = 10 and 0.986 at C = 100 (1.0 on the null directions of the features,
# which move no value): C = 10 diverges, C = 100 converges. 10000 steps: 100 periods at C = 100.
# `+experiment=baird_target` sweeps C over 10, 100, 300, 1000; its runs at C = 100 are
# baird_target_c100's.
defaults:
  - baird
  - _self_
experiment:
  name: baird_target
  note: "not in the paper: C = 10, 100, 300, 1000 at baird's lr 0.1, 10000 steps, 16 trials"
train:
  steps: 10000
method:
  target_period: 10
hydra:
  sweeper:
    params:
      method: td
      method.target_period: 10,100,300,1000
