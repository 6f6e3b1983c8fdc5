# @package _global_
# Baird's star (Baird 1995; Sutton & Barto 2018 §11.2): 7 states, dashed/solid, rewards 0,
# gamma 0.99, behaviour dashed 6/7, target policy solid; the classic linear features.
env:
  name: baird
  gamma: 0.99
  encoding: features
