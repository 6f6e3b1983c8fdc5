# Temporal Difference: semi-gradient, (w_prediction, w_bootstrap) = (1, 0).
name: td
