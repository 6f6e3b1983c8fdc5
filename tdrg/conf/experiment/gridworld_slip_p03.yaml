# @package _global_
# gridworld_slip at p = 0.3 alone: the config its claims are judged at (conf/claims.yaml).
# `+experiment=gridworld_slip` runs p = 0.1, 0.2 and 0.3; this one runs 0.3 only.
defaults:
  - gridworld_slip
  - _self_
experiment:
  name: gridworld_slip_p03
env:
  slip: 0.3
hydra:
  sweeper:
    params:
      env.slip: 0.3
