# @package _global_
# baird_target at C = 100 alone: the config its convergence claim is judged at.
defaults:
  - baird_target
  - _self_
experiment:
  name: baird_target_c100
method:
  target_period: 100
hydra:
  sweeper:
    params:
      method.target_period: 100
