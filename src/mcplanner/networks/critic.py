"""A lightweight goal-conditioned value V(s, g): an MLP, trained by expectile regression (GCIVL-style)."""

from collections.abc import Sequence

import flax.linen as nn
import jax.numpy as jnp

from mcplanner.networks.embeddings import position_features


class GoalValue(nn.Module):
    """(obs [B, d], goal [B, d]) -> value [B] (~ minus the discounted steps to the goal)."""

    hidden: Sequence[int] = (256, 256)
    position_freqs: int = 0  # > 0: also Fourier features of obs's and goal's xy (networks/embeddings.py)

    @nn.compact
    def __call__(self, obs, goal):
        h = jnp.concatenate([obs, goal], axis=-1)
        if self.position_freqs:
            xy = jnp.concatenate([obs[..., :2], goal[..., :2]], axis=-1)
            h = jnp.concatenate([h, position_features(xy, self.position_freqs)], axis=-1)
        for width in self.hidden:
            h = nn.gelu(nn.LayerNorm()(nn.Dense(width)(h)))
        return nn.Dense(1)(h)[..., 0]


def steps_to_goal(value, discount):
    """Invert V = -(1 - gamma^d) / (1 - gamma) into d, the estimated number of steps to the goal."""
    inner = jnp.clip(1.0 + (1.0 - discount) * value, 1e-6, 1.0)
    return jnp.log(inner) / jnp.log(discount)
