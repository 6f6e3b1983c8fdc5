# @package _global_
# Beyond the paper: expected one-step emphatic TD on Baird's star (Sutton, Mahmood & White
# 2016; Sutton & Barto 2018 §11.8, Figure 11.6) at the book's α = 0.03 (lr 0.105: 2·lr/49 =
# α/7) for the book's 1000 sweeps, from 16 seeded inits (`model.init=book`: the book's run).
defaults:
  - override /env: baird
  - override /model: linear
  - override /method: etd
experiment:
  name: baird_emphatic
  trials: {quick: 16, paper: 50}
  note: "not in the paper: the book's α and 1000 sweeps from 16 seeded inits"
trials: ${experiment.trials.${scale.name}}
train:
  lr: 0.105
  steps: 1000
eval:
  every: 20
hydra:
  sweeper:
    params:
      seed: range(0,${experiment.trials.${scale.name}},${trials})
