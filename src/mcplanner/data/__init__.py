"""Datasets: OGBench-protocol generation, loading, trajectory windows, normalization."""
