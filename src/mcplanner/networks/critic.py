"""A lightweight goal-conditioned value V(s, g): an MLP, trained by expectile regression (GCIVL-style)."""

from collections.abc import Sequence

import flax.linen as nn
import jax.numpy as jnp


class GoalValue(nn.Module):
    """(obs [B, d], goal [B, d]) -> value [B] (~ minus the discounted steps to the goal)."""

    hidden: Sequence[int] = (256, 256)

    @nn.compact
    def __call__(self, obs, goal):
        h = jnp.concatenate([obs, goal], axis=-1)
        for width in self.hidden:
            h = nn.gelu(nn.LayerNorm()(nn.Dense(width)(h)))
        return nn.Dense(1)(h)[..., 0]
