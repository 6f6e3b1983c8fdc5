# Offline: full-batch training on a fixed dataset (the paper's main setting).
name: offline
