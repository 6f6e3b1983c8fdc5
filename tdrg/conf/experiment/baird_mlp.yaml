# @package _global_
# Beyond the paper: Baird's star with the MLP (64-64, ReLU) on one-hot states instead of the
# linear features. No claim attached: the report shows what happens.
defaults:
  - override /env: baird
experiment:
  name: baird_mlp
  trials: {quick: 5, paper: 20}
  note: "not in the paper: MLP 64-64 on one-hot states, 5 trials"
env:
  encoding: onehot
trials: ${experiment.trials.${scale.name}}
hydra:
  sweeper:
    params:
      seed: range(0,${experiment.trials.${scale.name}},${trials})
      method: td,rg
