"""Offline datasets: the paper's transitions, their cache and the distinct-state form."""
