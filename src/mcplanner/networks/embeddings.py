"""Sinusoidal positional embeddings of scalar times."""

import jax.numpy as jnp


def positional_embedding(x, dim, max_period=10_000.0):
    """x [B] (scaled to ~[0, 1000]) -> [B, dim] of sin/cos features at geometric frequencies."""
    half = dim // 2
    freqs = jnp.exp(-jnp.log(max_period) * jnp.arange(half) / half)
    args = x[:, None] * freqs[None, :]
    return jnp.concatenate([jnp.sin(args), jnp.cos(args)], axis=-1)
