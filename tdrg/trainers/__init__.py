"""Trainers: offline full batch (the paper's main setting)."""
