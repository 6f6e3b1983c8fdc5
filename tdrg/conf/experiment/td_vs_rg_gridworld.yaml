# @package _global_
# Fig. 2, 3, 4: TD vs RG on Grid World: reward during training and vs perturbation, TD beside
# RG from one init, and the count of bad RG policies (paper: 38 of 80, TD 0 of 80).
defaults:
  - override /env: gridworld
experiment:
  name: td_vs_rg_gridworld
  trials: {quick: 14, paper: 80}
  trials_reason: "14 = what the quick suite's 90 minutes allow (docs/experiments.md); at 14 the paired, trend and typical claims (13 or fewer runs at the paper's effect, --plan) are reachable; td_bad_count_gridworld (59: bound 0.05 from the paper's 80 of 80), central_thesis_gridworld (20) and rg_bad_count_gridworld (210) need more and are listed as needing more"
  note: "quick: ${experiment.trials.quick} of the paper's ${experiment.trials.paper} trials, 20000 of its 30000 steps"
hydra:
  sweeper:
    params:
      seed: range(${experiment.seed_base},${tdrg.add:${experiment.seed_base},${experiment.trials.${scale.name}}},${trials})
      method: td,rg
