"""Baselines on the same backbone, one file each."""
