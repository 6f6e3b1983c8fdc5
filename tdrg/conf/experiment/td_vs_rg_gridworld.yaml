# @package _global_
# Fig. 2, 3, 4: TD vs RG on Grid World: reward during training and vs perturbation, TD beside
# RG from one init, and the count of bad RG policies (paper: 38 of 80, TD 0 of 80).
defaults:
  - override /env: gridworld
experiment:
  name: td_vs_rg_gridworld
  trials: {quick: 14, paper: 80}
  trials_reason: "14 = the largest --plan count of its claims that quick scale can reach: td_bad_count_gridworld (all-or-none: 14 runs with no exception bound the exception rate below 0.2); rg_bad_count_gridworld's equivalence to 38/80 needs 210 and is listed as needing more"
  note: "quick: ${experiment.trials.quick} of the paper's ${experiment.trials.paper} trials, 20000 of its 30000 steps"
hydra:
  sweeper:
    params:
      method: td,rg
      seed: range(${experiment.seed_base},${tdrg.add:${experiment.seed_base},${experiment.trials.${scale.name}}},${trials})
