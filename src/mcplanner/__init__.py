"""MCPlanner: Multi-scale Consistency Planning with a single GCTM, in JAX."""

__version__ = '0.1.0'
