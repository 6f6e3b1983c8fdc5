# @package _global_
# Beyond the paper: Grid World with slip p (the action replaced by a uniform one with
# probability p; Sutton & Barto 2018 §11.5): single-sample RG is biased toward low-variance
# values, double-sampling RG (rg_ds) is not, TD is the fixed point of the expected update.
# Ground truth by value iteration on the known model; 10 sampled next states per (s, a).
# Quick scale is cut to fit `make beyond-quick`: 64-64 wide, 3000 steps, lr 1e-3.
defaults:
  - override /env: gridworld
experiment:
  name: gridworld_slip
  trials: {quick: 5, paper: 20}
  steps: {quick: 3000, paper: 30000}
  hidden: {quick: [64, 64], paper: [512, 1024, 1024]}
  note: "not in the paper: quick 64-64 wide, 3000 steps at lr 1e-3, 5 trials; paper 30000 steps"
env:
  slip: 0.1
trials: ${experiment.trials.${scale.name}}
train:
  steps: ${experiment.steps.${scale.name}}
  hidden: ${experiment.hidden.${scale.name}}
  lr: 1.0e-3
method:
  terminal: mask  # terminal values 0, as in the MDP: the paper's bootstrap-through-terminals regime would mask the slip's effect
eval:
  every: 250
  draws: 0
hydra:
  sweeper:
    params:
      seed: range(0,${experiment.trials.${scale.name}},${trials})
      env.slip: 0.1,0.2,0.3
      method: td,rg,rg_ds
