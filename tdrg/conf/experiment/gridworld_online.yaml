# @package _global_
# Fig. 6: Grid World online: on-policy DQN with replay, batch 16, buffer 30000, epsilon 0.2,
# lr 5e-4, no target network.
defaults:
  - override /env: gridworld
  - override /setting: online
experiment:
  name: gridworld_online
  trials: {quick: 4, paper: 10}
  note: "trials unspecified in the paper: 10 at paper scale (our choice), 4 at quick (5000 steps)"
hydra:
  sweeper:
    params:
      method: td,rg
      seed: range(0,${experiment.trials.${scale.name}},${trials})
