# @package _global_
# The quick Grid World preset as it is (20000 steps, lr 1e-4 x 0.85 every 3000, 512-1024-1024).
