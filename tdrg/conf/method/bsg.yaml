# Backward-semi gradient: RG - TD, (0, 1).
name: bsg
