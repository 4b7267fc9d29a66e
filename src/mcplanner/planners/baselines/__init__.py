"""Baselines on the same backbone, one file each: each gives `plan`, the verb of planners/mcplanner.plan."""
