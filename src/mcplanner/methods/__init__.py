"""The baselines' model math on the shared backbone, one module per method: its training loss and its sampler
(flow_matching: the plain FM loss, update and Euler sampler that the others and the benchmarks build on).
Training imports the losses and planners/baselines the samplers, so both sides share one definition."""
