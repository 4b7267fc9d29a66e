"""Planners: MCPlanner's inference (Alg. 2) and baselines on the same backbone."""
