"""A 1D temporal U-Net over trajectories that takes two times t and s and the condition (SongUNet-style).

Call contract: (x_t [B, H, D], t [B], s [B], cond [B, C]) -> [B, H, D] (the raw network output F; the
preconditioned g and G live in mcplanner.gctm.model).
"""

from collections.abc import Sequence

import flax.linen as nn
import jax.numpy as jnp

from mcplanner.networks.conv import Conv
from mcplanner.networks.embeddings import positional_embedding


def _groups(channels):
    for g in (8, 4, 2, 1):
        if channels % g == 0:
            return g
    return 1


def _conv_class(as_matmul):
    """nn.Conv, or the same convolution as one matmul (networks/conv.py: the same parameters and outputs)."""
    return Conv if as_matmul else nn.Conv


class ResBlock(nn.Module):
    channels: int
    kernel: int
    conv_as_matmul: bool = False

    @nn.compact
    def __call__(self, x, emb):
        conv = _conv_class(self.conv_as_matmul)
        h = nn.silu(nn.GroupNorm(num_groups=_groups(x.shape[-1]))(x))
        h = conv(self.channels, (self.kernel,))(h)
        # FiLM: the time and condition embedding scales and shifts every channel.
        scale, shift = jnp.split(nn.Dense(2 * self.channels)(emb), 2, axis=-1)
        h = nn.GroupNorm(num_groups=_groups(self.channels))(h) * (1.0 + scale[:, None]) + shift[:, None]
        h = conv(self.channels, (self.kernel,), kernel_init=nn.initializers.zeros)(nn.silu(h))
        skip = x if x.shape[-1] == self.channels else conv(self.channels, (1,))(x)
        return (skip + h) / jnp.sqrt(2.0)


class TemporalUNet(nn.Module):
    out_dim: int
    width: int = 64
    channel_mults: Sequence[int] = (1, 2, 4)
    kernel: int = 5
    emb_dim: int = 128
    # The planner's calls (small batches, gradients w.r.t. the input only) run about 2x faster on CPU with the
    # convolutions as matmuls; training's weight gradients are faster with XLA's convolution.
    conv_as_matmul: bool = False

    @nn.compact
    def __call__(self, x, t, s, cond):
        # Two time embedding layers (t and s), as in CTM-style codebases, summed with the condition's.
        e_t = nn.Dense(self.emb_dim)(nn.silu(nn.Dense(self.emb_dim)(positional_embedding(1000.0 * t, self.emb_dim))))
        e_s = nn.Dense(self.emb_dim)(nn.silu(nn.Dense(self.emb_dim)(positional_embedding(1000.0 * s, self.emb_dim))))
        e_c = nn.Dense(self.emb_dim)(nn.silu(nn.Dense(self.emb_dim)(cond)))
        emb = nn.silu(e_t + e_s + e_c)

        conv = _conv_class(self.conv_as_matmul)
        block = lambda channels: ResBlock(channels, self.kernel, self.conv_as_matmul)  # noqa: E731
        h = conv(self.width, (self.kernel,))(x)
        skips = []
        for level, mult in enumerate(self.channel_mults):
            h = block(self.width * mult)(h, emb)
            skips.append(h)
            if level < len(self.channel_mults) - 1:
                h = conv(h.shape[-1], (3,), strides=(2,))(h)
        h = block(h.shape[-1])(h, emb)
        for level, mult in reversed(list(enumerate(self.channel_mults))):
            if level < len(self.channel_mults) - 1:
                h = jnp.repeat(h, 2, axis=1)
                h = conv(h.shape[-1], (3,))(h)
            h = block(self.width * mult)(jnp.concatenate([h, skips[level]], axis=-1), emb)
        h = nn.silu(nn.GroupNorm(num_groups=_groups(h.shape[-1]))(h))
        return conv(self.out_dim, (self.kernel,), kernel_init=nn.initializers.zeros)(h)
