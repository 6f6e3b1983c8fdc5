# RG with double sampling: the residual on one next-state sample times the gradient of the
# residual on an independent one (unbiased for the mean squared Bellman error). Needs a dataset
# that can draw a second next state (env=gridworld; with env.slip > 0 it differs).
name: rg_ds
