# @package _global_
# Fig. 11: the backward-semi gradient alone on Grid World, lr 1e-6 x 0.65 every 3000 steps
# (method=bsg carries that schedule): every value falls, the loss rises late, the traps end
# with the three highest values and the goal with the lowest.
defaults:
  - override /env: gridworld
  - override /method: bsg
experiment:
  name: bsg_gridworld
  trials: {quick: 5, paper: 10}
  trials_reason: "5: its claims are the paper's one example, 'typical' (5 of 5 decide)"
  note: "trials unspecified in the paper: 10 at paper scale (our choice), ${experiment.trials.quick} at quick"
hydra:
  sweeper:
    params:
      seed: range(${experiment.seed_base},${tdrg.add:${experiment.seed_base},${experiment.trials.${scale.name}}},${trials})
