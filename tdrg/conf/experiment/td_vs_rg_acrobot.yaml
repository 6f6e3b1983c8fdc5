# @package _global_
# Fig. 2, 3: TD vs RG on Acrobot: reward during training and vs perturbation.
defaults:
  - override /env: acrobot
experiment:
  name: td_vs_rg_acrobot
  trials: {quick: 8, paper: 10}
  trials_reason: "8 pairs: the paired claims' 80 % power at d_z = 1 (--plan)"
  note: "quick: ${experiment.trials.quick} of the paper's ${experiment.trials.paper} trials; the quick preset showed no TD advantage on seeds 0-2 (docs/presets.md)"
hydra:
  sweeper:
    params:
      seed: range(${experiment.seed_base},${tdrg.add:${experiment.seed_base},${experiment.trials.${scale.name}}},${trials})
      method: td,rg
