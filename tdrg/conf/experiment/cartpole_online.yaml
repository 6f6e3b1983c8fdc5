# @package _global_
# Fig. 10: Cart Pole online: batch 1024, buffer 50000, epsilon 0.2, 20 trials (paper: TD 20 of
# 20 with V_pT < 7.69, RG 3 of 20 near-good).
defaults:
  - override /env: cartpole
  - override /setting: online
experiment:
  name: cartpole_online
  trials: {quick: 14, paper: 20}
  trials_reason: "14: td_online_cartpole and td_vo_online_cartpole are all-or-none (14 runs with no exception decide)"
  note: "quick: ${experiment.trials.quick} of the paper's ${experiment.trials.paper} trials, a 64-128-128 net, 3000 steps"
hydra:
  sweeper:
    params:
      seed: range(${experiment.seed_base},${tdrg.add:${experiment.seed_base},${experiment.trials.${scale.name}}},${trials})
      method: td,rg
