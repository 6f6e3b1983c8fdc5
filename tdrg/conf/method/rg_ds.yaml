# RG on the dataset's drawn model: the gradient of the squared mean residual over the draws of
# each (s, a) (every pair of draws j, k, j = k included). Not Baird's independent-pair double
# sampling (j != k), which is unbiased over fresh draws but unbounded below on a fixed dataset
# (tdrg/training/gradients.py, tests/training/test_double_sampling.py). Needs a dataset that
# can draw several next states (env=gridworld; with env.slip > 0 they differ).
name: rg_ds
