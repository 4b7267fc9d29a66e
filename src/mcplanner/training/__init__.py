"""Training: the jitted MCPlanner update (Alg. 1), the critic update, checkpoints, logs, the train loop."""
