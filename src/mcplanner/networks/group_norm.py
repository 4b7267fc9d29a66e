"""Group normalization over [B, H, C] sequences, with its group statistics as matrix products.

The same function and parameters as `flax.linen.GroupNorm` (its `scale` and `bias`, epsilon 1e-6, the variance as
E[x^2] - E[x]^2 clipped at 0), so that checkpoints of either load into the other. Flax reshapes C into (groups,
C / groups) and reduces over H and the channels of each group; XLA's CPU backend runs those strided reductions
slowly: they took 31% of the `cpu` U-Net's forward time at the planner's batch of 16 candidates
(bench/norm_bench.py; docs/RESULTS.md, "Decision latency"). Here a group's sums are one contraction with a
[C, groups] indicator matrix, and the normalization and the affine map fold into one multiply-add per element.
"""

import flax.linen as nn
import jax
import jax.numpy as jnp


def group_indicator(channels, groups):
    """[C, groups]: 1 where channel c belongs to group g (contiguous blocks of C / groups channels)."""
    return jnp.repeat(jnp.eye(groups, dtype=jnp.float32), channels // groups, axis=0)


class GroupNorm(nn.Module):
    """x [B, H, C] -> [B, H, C], normalized per sample and group over H and the group's channels."""

    num_groups: int
    epsilon: float = 1e-6

    @nn.compact
    def __call__(self, x):
        channels = x.shape[-1]
        if channels % self.num_groups:
            raise ValueError(f'GroupNorm: {channels} channels do not split into {self.num_groups} groups')
        scale = self.param('scale', nn.initializers.ones, (channels,))
        bias = self.param('bias', nn.initializers.zeros, (channels,))
        member = group_indicator(channels, self.num_groups)  # [C, G]
        count = x.shape[-2] * (channels // self.num_groups)
        mean = jnp.einsum('bhc,cg->bg', x, member) / count
        mean_sq = jnp.einsum('bhc,cg->bg', x * x, member) / count
        inv_std = jax.lax.rsqrt(jnp.maximum(mean_sq - mean * mean, 0.0) + self.epsilon)
        gain = (inv_std @ member.T) * scale  # [B, C]
        offset = bias - (mean @ member.T) * gain
        return x * gain[:, None] + offset[:, None]
