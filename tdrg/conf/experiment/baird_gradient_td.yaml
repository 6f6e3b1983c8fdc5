# @package _global_
# Beyond the paper: gradient-TD on Baird's star (Sutton et al. 2009; Sutton & Barto 2018 §11.7,
# Figure 11.5): expected TDC and GTD2 on the classic linear features at the book's α = 0.005
# (lr 0.0175: 2·lr/49 = α/7, as for baird's TD) and β = 0.05 (method.beta_ratio 10), for the
# book's 1000 sweeps. `model.init=book` gives the book's own run; the sweep starts from
# torch's seeded init, so the claims hold the book's statement for any initial weights.
defaults:
  - override /env: baird
  - override /model: linear
  - override /method: tdc
experiment:
  name: baird_gradient_td
  trials: {quick: 16, paper: 50}
  note: "not in the paper: the book's α, β and 1000 sweeps from 16 seeded inits (the fewest an all-or-none claim can reproduce with is 14)"
trials: ${experiment.trials.${scale.name}}
train:
  lr: 0.0175
  steps: 1000
eval:
  every: 20
hydra:
  sweeper:
    params:
      seed: range(0,${experiment.trials.${scale.name}},${trials})
      method: tdc,gtd2
