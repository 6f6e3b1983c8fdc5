# @package _global_
# Fig. 2, 3: TD vs RG on Mountain Car: reward during training and vs perturbation.
defaults:
  - override /env: mountaincar
experiment:
  name: td_vs_rg_mountaincar
  trials: {quick: 8, paper: 10}
  tuned_seeds: "0-9"  # the quick preset was chosen on these (docs/presets.md)
  seed_base: 10
  trials_reason: "8 pairs: the paired claims' 80 % power at d_z = 1 (--plan)"
  note: "quick: ${experiment.trials.quick} of the paper's ${experiment.trials.paper} trials at the quick preset (docs/presets.md), seeds past the tuning seeds 0-9"
hydra:
  sweeper:
    params:
      seed: range(${experiment.seed_base},${tdrg.add:${experiment.seed_base},${experiment.trials.${scale.name}}},${trials})
      method: td,rg
