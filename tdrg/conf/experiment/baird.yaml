# @package _global_
# Beyond the paper: Baird's star (Baird 1995; Sutton & Barto 2018 §11.2) with a linear Q on the
# classic features: off-policy semi-gradient TD's weights grow without bound, RG converges.
# All trials of a method stack into one job (the problem has 16 parameters).
defaults:
  - override /env: baird
  - override /model: linear
experiment:
  name: baird
  trials: {quick: 16, paper: 50}
  note: "not in the paper: 16 trials (the fewest an all-or-none claim can reproduce with is 14)"
trials: ${experiment.trials.${scale.name}}
hydra:
  sweeper:
    params:
      seed: range(0,${experiment.trials.${scale.name}},${trials})
      method: td,rg
