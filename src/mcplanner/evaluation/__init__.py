"""OGBench evaluation protocol, metrics, published numbers, tables and plots."""
