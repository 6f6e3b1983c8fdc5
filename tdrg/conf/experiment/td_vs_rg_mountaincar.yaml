# @package _global_
# Fig. 2, 3: TD vs RG on Mountain Car: reward during training and vs perturbation.
defaults:
  - override /env: mountaincar
experiment:
  name: td_vs_rg_mountaincar
  trials: {quick: 5, paper: 10}
  note: "quick: 5 of the paper's 10 trials at the quick preset (docs/presets.md)"
hydra:
  sweeper:
    params:
      method: td,rg
      seed: range(0,${experiment.trials.${scale.name}},${trials})
