# @package _global_
# Cart Pole: step +1, terminal -5. Dataset: first 100 random-play episodes, seed 100 (2184).
env:
  name: cartpole
  gamma: 0.87
data:
  seed: 100
  episodes: 100
