# @package _global_
# Fig. 2, 3, 4: TD vs RG on Grid World: reward during training and vs perturbation, TD beside
# RG from one init, and the count of bad RG policies (paper: 38 of 80, TD 0 of 80).
defaults:
  - override /env: gridworld
experiment:
  name: td_vs_rg_gridworld
  trials: {quick: 8, paper: 80}
  note: "quick: 8 of the paper's 80 trials, 20000 of its 30000 steps"
hydra:
  sweeper:
    params:
      method: td,rg
      seed: range(0,${experiment.trials.${scale.name}},${trials})
