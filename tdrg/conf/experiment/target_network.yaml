# @package _global_
# Beyond the paper: target-network TD (DQN's copy refreshed every C steps; Zhang, Boehmer &
# Whiteson 2019 for the residual family) beside RG, on Grid World and Cart Pole. Exploratory:
# a figure and a table, no claim. C = 0 is the paper's TD. Quick scale is cut to fit the
# 20-minute `make beyond-quick` on 2 shared cores: 64-64 wide, 3000 steps, so its periods are
# C = 10 and 100 (300 and 30 refreshes; at C = 1000 three refreshes of a six-step path would
# measure the horizon, not the target); paper: C = 100 and 1000 over 30000 steps.
experiment:
  name: target_network
  trials: {quick: 2, paper: 10}
  steps: {quick: 3000, paper: 30000}
  hidden: {quick: [64, 64], paper: [512, 1024, 1024]}
  periods: {quick: "0,10,100", paper: "0,100,1000"}
  note: "not in the paper: quick 64-64 wide, 3000 steps, C = 10 and 100, 2 trials; paper 30000 steps, C = 100 and 1000, on both envs"
trials: ${experiment.trials.${scale.name}}
train:
  steps: ${experiment.steps.${scale.name}}
  hidden: ${experiment.hidden.${scale.name}}
eval:
  every: 250
hydra:
  sweeper:
    params:
      seed: range(0,${experiment.trials.${scale.name}},${trials})
      env: gridworld,cartpole
      method: td,rg
      method.target_period: ${experiment.periods.${scale.name}}
