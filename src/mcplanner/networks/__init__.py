"""Flax modules: the two-time temporal U-Net and the goal-conditioned critic."""
