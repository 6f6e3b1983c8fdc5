# @package _global_
# Beyond the paper: Baird's residual algorithms on the star, gradient (1, phi) between TD (0)
# and RG (1): where between them divergence stops (Baird 1995). Exploratory: no claim.
defaults:
  - override /env: baird
  - override /model: linear
  - override /method: residual
experiment:
  name: baird_residual
  trials: {quick: 5, paper: 20}
  note: "not in the paper: phi 0.02 to 0.3, 5 trials each (not 0.5: its runs would join the baird group, the default phi)"
trials: ${experiment.trials.${scale.name}}
hydra:
  sweeper:
    params:
      method.phi: 0.02,0.05,0.1,0.2,0.3
      seed: range(0,${experiment.trials.${scale.name}},${trials})
