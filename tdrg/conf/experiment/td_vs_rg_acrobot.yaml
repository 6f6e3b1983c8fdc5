# @package _global_
# Fig. 2, 3: TD vs RG on Acrobot: reward during training and vs perturbation.
defaults:
  - override /env: acrobot
experiment:
  name: td_vs_rg_acrobot
  trials: {quick: 3, paper: 10}
  note: "quick: 3 of the paper's 10 trials; the quick preset shows no TD advantage (docs/presets.md)"
hydra:
  sweeper:
    params:
      method: td,rg
      seed: range(0,${experiment.trials.${scale.name}},${trials})
