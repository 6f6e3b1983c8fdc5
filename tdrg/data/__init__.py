"""Datasets: Grid World's product set, the paper's random play (cached), the distinct-state
form every trainer uses, and the online replay buffer."""
