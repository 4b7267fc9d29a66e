"""A 1D temporal U-Net over trajectories that takes two times t and s and the condition (SongUNet-style).

Call contract: (x_t [B, H, D], t [B], s [B], cond [B, C]) -> [B, H, D] (the raw network output F; the
preconditioned g and G live in mcplanner.gctm.model).
"""

from collections.abc import Sequence

import flax.linen as nn
import jax.numpy as jnp

from mcplanner.networks.embeddings import positional_embedding
from mcplanner.networks.group_norm import GroupNorm


def _groups(channels):
    for g in (8, 4, 2, 1):
        if channels % g == 0:
            return g
    return 1


class ResBlock(nn.Module):
    channels: int
    kernel: int
    norm: type = GroupNorm

    @nn.compact
    def __call__(self, x, emb):
        h = nn.silu(self.norm(num_groups=_groups(x.shape[-1]))(x))
        h = nn.Conv(self.channels, (self.kernel,))(h)
        # FiLM: the time and condition embedding scales and shifts every channel.
        scale, shift = jnp.split(nn.Dense(2 * self.channels)(emb), 2, axis=-1)
        h = self.norm(num_groups=_groups(self.channels))(h) * (1.0 + scale[:, None]) + shift[:, None]
        h = nn.Conv(self.channels, (self.kernel,), kernel_init=nn.initializers.zeros)(nn.silu(h))
        skip = x if x.shape[-1] == self.channels else nn.Conv(self.channels, (1,))(x)
        return (skip + h) / jnp.sqrt(2.0)


class TemporalUNet(nn.Module):
    out_dim: int
    width: int = 64
    channel_mults: Sequence[int] = (1, 2, 4)
    kernel: int = 5
    emb_dim: int = 128
    norm: type = GroupNorm  # the normalization module (bench/norm_bench.py times flax.linen.GroupNorm in its place)

    @nn.compact
    def __call__(self, x, t, s, cond):
        # Two time embedding layers (t and s), as in CTM-style codebases, summed with the condition's.
        e_t = nn.Dense(self.emb_dim)(nn.silu(nn.Dense(self.emb_dim)(positional_embedding(1000.0 * t, self.emb_dim))))
        e_s = nn.Dense(self.emb_dim)(nn.silu(nn.Dense(self.emb_dim)(positional_embedding(1000.0 * s, self.emb_dim))))
        e_c = nn.Dense(self.emb_dim)(nn.silu(nn.Dense(self.emb_dim)(cond)))
        emb = nn.silu(e_t + e_s + e_c)

        h = nn.Conv(self.width, (self.kernel,))(x)
        skips = []
        for level, mult in enumerate(self.channel_mults):
            h = ResBlock(self.width * mult, self.kernel, self.norm)(h, emb)
            skips.append(h)
            if level < len(self.channel_mults) - 1:
                h = nn.Conv(h.shape[-1], (3,), strides=(2,))(h)
        h = ResBlock(h.shape[-1], self.kernel, self.norm)(h, emb)
        for level, mult in reversed(list(enumerate(self.channel_mults))):
            if level < len(self.channel_mults) - 1:
                h = jnp.repeat(h, 2, axis=1)
                h = nn.Conv(h.shape[-1], (3,))(h)
            h = ResBlock(self.width * mult, self.kernel, self.norm)(jnp.concatenate([h, skips[level]], axis=-1), emb)
        h = nn.silu(self.norm(num_groups=_groups(h.shape[-1]))(h))
        return nn.Conv(self.out_dim, (self.kernel,), kernel_init=nn.initializers.zeros)(h)
