# @package _global_
# Quick Mountain Car: inputs scaled to about [-1, 1] (raw velocity is +-0.07), a narrower
# net, lr 1e-3 x 0.75 every 1000, 2000 steps. Greedy policies flip between checkpoints, so
# evaluate densely (every 50 steps, 20 episodes) and compare the mean reward over the second
# half of training. Validated on seeds 50-59 (docs/presets.md).
env:
  obs_scale: true
scale:
  note: "obs scaled, 64-128-128, lr 1e-3 x 0.75 every 1000, 2000 steps; eval every 50, 20 episodes"
train:
  steps: 2000
  lr: 1.0e-3
  lr_decay: 0.75
  lr_decay_every: 1000
  hidden: [64, 128, 128]
  log_every: 20
eval:
  every: 50
  episodes: 20
