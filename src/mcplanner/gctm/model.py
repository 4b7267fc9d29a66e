"""The GCTM: the U-Net wrapped with EDM-style preconditioning, giving g(x_t, t, s; c) and G(x_t, t, s; c)."""

import dataclasses

import jax.numpy as jnp

from mcplanner.gctm.parametrization import G_from_g, preconditioning
from mcplanner.networks.unet import TemporalUNet


def condition(start, goal, stride):
    """c = (s_start, s_goal, temporal resolution): [B, 2 obs_dim + 1]; stride enters as log2(stride) / 5."""
    return jnp.concatenate([start, goal, (jnp.log2(stride.astype(jnp.float32)) / 5.0)[:, None]], axis=-1)


@dataclasses.dataclass(frozen=True)
class GCTM:
    """Stateless: params are passed to every call. Shapes: x [B, H, D], t, s [B], cond [B, C]."""

    net: TemporalUNet
    var0: float  # Var(x0), Var(x1), Cov(x0, x1) per element, from normalized (trajectory, prior) pairs
    var1: float
    cov01: float
    prior_sigma: float  # std of the latent eps that perturbs x1

    def g(self, params, x_t, t, s, cond):
        c_in, c_skip, c_out = preconditioning(t, self.var0, self.var1, self.cov01)
        f = self.net.apply(params, c_in[:, None, None] * x_t, t, s, cond)
        return c_skip[:, None, None] * x_t + c_out[:, None, None] * f

    def G(self, params, x_t, t, s, cond):
        return G_from_g(x_t, t, s, self.g(params, x_t, t, s, cond))

    def denoiser(self, params, cond):
        """x, t -> g(x, t, t; c): the FM ODE's x0-prediction, for the teacher's Heun steps."""
        return lambda x, t: self.g(params, x, t, t, cond)


def make_gctm(model_config, out_dim, stats):
    net = TemporalUNet(
        out_dim=out_dim,
        width=model_config.width,
        channel_mults=tuple(model_config.channel_mults),
        kernel=model_config.kernel,
        emb_dim=model_config.emb_dim,
    )
    return GCTM(
        net=net,
        var0=float(stats['var0']),
        var1=float(stats['var1']),
        cov01=float(stats['cov01']),
        prior_sigma=float(model_config.prior_sigma),
    )
