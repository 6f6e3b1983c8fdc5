# @package _global_
# Fig. 2, 3, 8: TD vs RG on Cart Pole: reward, robustness, V_O / V_pT / V_T per trial and the
# loss; the probe (paper: RG V_pT and V_T > 7.69 in 9 of 10).
defaults:
  - override /env: cartpole
experiment:
  name: td_vs_rg_cartpole
  trials: {quick: 10, paper: 10}
  note: "quick: the paper's 10 trials on a 64-128-128 net, 2000 steps, inputs scaled"
hydra:
  sweeper:
    params:
      method: td,rg
      seed: range(0,${experiment.trials.${scale.name}},${trials})
