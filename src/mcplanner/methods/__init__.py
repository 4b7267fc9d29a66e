"""The baselines' model math on the shared backbone, one module per method: its training loss and its sampler.
Training imports the losses and planners/baselines the samplers, so both sides share one definition."""
