# Residual Gradient: the true gradient of the Bellman loss, (1, 1).
name: rg
