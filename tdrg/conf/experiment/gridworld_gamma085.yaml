# @package _global_
# Fig. 5: Grid World with gamma 0.85 and initial lr 1e-3: RG's non-terminal values sit at the
# threshold -0.01 / 0.15 = -0.0667 (bad regime), TD's above it.
defaults:
  - override /env: gridworld
experiment:
  name: gridworld_gamma085
  trials: {quick: 5, paper: 10}
  trials_reason: "5: td_above_threshold_gamma085 is 'typical' (5 of 5 decide); rg_at_threshold_gamma085 needs 11 RG runs that miss the goal, listed as needing more"
  note: "trials unspecified in the paper: 10 at paper scale (our choice), ${experiment.trials.quick} at quick"
gamma: 0.85
train:
  lr: 1.0e-3
hydra:
  sweeper:
    params:
      seed: range(${experiment.seed_base},${tdrg.add:${experiment.seed_base},${experiment.trials.${scale.name}}},${trials})
      method: td,rg
