# @package _global_
# Glorot-uniform weights and zero biases instead of torch's default init (the paper does not say).
train:
  init: xavier
