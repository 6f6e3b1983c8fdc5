# @package _global_
# Fig. 9: Cart Pole with gamma 0.8 (threshold 1 / 0.2 = 5): RG's V_pT above 5 in 9 of 10.
defaults:
  - override /env: cartpole
experiment:
  name: cartpole_gamma08
  trials: {quick: 14, mid: 14, paper: 10}
  tuned_seeds: "0-9"  # the quick and mid Cart Pole presets were chosen on these (docs/presets.md)
  seed_base: 10
  trials_reason: "14: td_vpt_gamma08 is all-or-none (14 runs with no exception decide)"
  note: "${scale.name}: ${experiment.trials.${scale.name}} trials (the paper: ${experiment.trials.paper}) at the ${scale.name} Cart Pole preset"
gamma: 0.8
hydra:
  sweeper:
    params:
      seed: range(${experiment.seed_base},${tdrg.add:${experiment.seed_base},${experiment.trials.${scale.name}}},${trials})
      method: td,rg
