"""Sinusoidal positional embeddings of scalar times."""

import jax.numpy as jnp


def positional_embedding(x, dim, max_period=10_000.0):
    """x [B] (scaled to ~[0, 1000]) -> [B, dim] of sin/cos features at geometric frequencies."""
    half = dim // 2
    freqs = jnp.exp(-jnp.log(max_period) * jnp.arange(half) / half)
    args = x[:, None] * freqs[None, :]
    return jnp.concatenate([jnp.sin(args), jnp.cos(args)], axis=-1)


def position_features(xy, n_freq):
    """sin and cos of coordinates (a maze's xy, normalized) at frequencies pi * 2^k, k < n_freq:
    [..., n] -> [..., 2 n n_freq]. A small conv net turns raw coordinates into a wall map slowly; these make
    "which cell is this keyframe in" a linear read-out (docs/CONFIGS.md)."""
    freqs = jnp.pi * 2.0 ** jnp.arange(n_freq, dtype=jnp.float32)
    angles = xy[..., None] * freqs
    return jnp.concatenate([jnp.sin(angles), jnp.cos(angles)], axis=-1).reshape(*xy.shape[:-1], -1)
