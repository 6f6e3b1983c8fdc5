# @package _global_
# Fig. 9: Cart Pole with gamma 0.8 (threshold 1 / 0.2 = 5): RG's V_pT above 5 in 9 of 10.
defaults:
  - override /env: cartpole
experiment:
  name: cartpole_gamma08
  trials: {quick: 10, paper: 10}
  note: "quick: the paper's 10 trials at the quick Cart Pole preset"
gamma: 0.8
hydra:
  sweeper:
    params:
      method: td,rg
      seed: range(0,${experiment.trials.${scale.name}},${trials})
