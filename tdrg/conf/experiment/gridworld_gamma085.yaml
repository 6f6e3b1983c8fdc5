# @package _global_
# Fig. 5: Grid World with gamma 0.85 and initial lr 1e-3: RG's non-terminal values sit at the
# threshold -0.01 / 0.15 = -0.0667 (bad regime), TD's above it.
defaults:
  - override /env: gridworld
experiment:
  name: gridworld_gamma085
  trials: {quick: 4, paper: 10}
  note: "trials unspecified in the paper: 10 at paper scale (our choice), 4 at quick"
gamma: 0.85
train:
  lr: 1.0e-3
hydra:
  sweeper:
    params:
      method: td,rg
      seed: range(0,${experiment.trials.${scale.name}},${trials})
