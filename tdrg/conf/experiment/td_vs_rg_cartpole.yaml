# @package _global_
# Fig. 2, 3, 8: TD vs RG on Cart Pole: reward, robustness, V_O / V_pT / V_T per trial and the
# loss; the probe (paper: RG V_pT and V_T > 7.69 in 9 of 10).
defaults:
  - override /env: cartpole
experiment:
  name: td_vs_rg_cartpole
  trials: {quick: 14, mid: 14, paper: 10}
  tuned_seeds: "0-9"  # the quick and mid Cart Pole presets were chosen on these (docs/presets.md)
  seed_base: 10
  trials_reason: "14: td_good_regime_cartpole and td_vt_cartpole are all-or-none claims (14 runs with no exception bound the exception rate below 0.2); the paired claims need 8"
  note: "${scale.name}: ${experiment.trials.${scale.name}} trials (the paper: ${experiment.trials.paper}) at the ${scale.name} Cart Pole preset"
hydra:
  sweeper:
    params:
      seed: range(${experiment.seed_base},${tdrg.add:${experiment.seed_base},${experiment.trials.${scale.name}}},${trials})
      method: td,rg
