"""The deterministic prior x1 of a start-goal query (Sec. 4.1): states interpolated, actions zero."""

import jax.numpy as jnp


def linear_prior(start, goal, horizon, act_dim):
    """start, goal [B, obs_dim] -> x1 [B, H, obs_dim + act_dim]: s_start -> s_goal linearly, zero actions."""
    w = jnp.linspace(0.0, 1.0, horizon)[None, :, None]
    states = (1.0 - w) * start[:, None, :] + w * goal[:, None, :]
    actions = jnp.zeros(states.shape[:2] + (act_dim,), states.dtype)
    return jnp.concatenate([states, actions], axis=-1)


def interpolate(x0, x1, t):
    """x_t = (1 - t) x0 + t x1 (Eq. 11); t [B]."""
    t = t[:, None, None]
    return (1.0 - t) * x0 + t * x1
