# @package _global_
# Fig. 6: Grid World online: on-policy DQN with replay, batch 16, buffer 30000, epsilon 0.2,
# lr 5e-4, no target network.
defaults:
  - override /env: gridworld
  - override /setting: online
experiment:
  name: gridworld_online
  trials: {quick: 8, paper: 10}
  trials_reason: "8 pairs: online_rg_lower_loss_gridworld's 80 % power at d_z = 1 (--plan)"
  note: "trials unspecified in the paper: 10 at paper scale (our choice), ${experiment.trials.quick} at quick (5000 steps)"
hydra:
  sweeper:
    params:
      seed: range(${experiment.seed_base},${tdrg.add:${experiment.seed_base},${experiment.trials.${scale.name}}},${trials})
      method: td,rg
