# @package _global_
# Fig. 10: Cart Pole online: batch 1024, buffer 50000, epsilon 0.2, 20 trials (paper: TD 20 of
# 20 with V_pT < 7.69, RG 3 of 20 near-good).
defaults:
  - override /env: cartpole
  - override /setting: online
experiment:
  name: cartpole_online
  trials: {quick: 10, paper: 20}
  note: "quick: 10 of the paper's 20 trials, a 64-128-128 net, 3000 steps"
hydra:
  sweeper:
    params:
      method: td,rg
      seed: range(0,${experiment.trials.${scale.name}},${trials})
