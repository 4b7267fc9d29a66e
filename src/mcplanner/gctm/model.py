"""The GCTM: the U-Net wrapped with EDM-style preconditioning, giving g(x_t, t, s; c) and G(x_t, t, s; c).

g works in residual coordinates r = x - line(c), where line(c) is the deterministic part of the prior (states
interpolated from start to goal, zero actions). Subtracting a function of c from x_t, x0 and g alike leaves
Eq. 5 and the FM ODE unchanged, but the network then sees the part of the trajectory it must predict: the
prior's latent eps (std 0.05) at t = 1, and the deviation from the straight line, whose scale grows ~100x from
stride 1 to stride 16. The preconditioning statistics are therefore per stride and per channel.
"""

import dataclasses

import jax.numpy as jnp
import numpy as np

from mcplanner.gctm.parametrization import G_from_g, preconditioning
from mcplanner.gctm.prior import linear_prior
from mcplanner.networks.embeddings import position_features
from mcplanner.networks.unet import TemporalUNet


def condition(start, goal, stride):
    """c = (s_start, s_goal, temporal resolution): [B, 2 obs_dim + 1]; stride enters as log2(stride) / 5."""
    return jnp.concatenate([start, goal, (jnp.log2(stride.astype(jnp.float32)) / 5.0)[:, None]], axis=-1)


def uniform_stats(strides, dim, var0=1.0, var1=0.9, cov01=0.8):
    """The same statistics for every stride and channel (benchmarks and tests that need no data)."""
    table = lambda v: [[float(v)] * dim for _ in strides]  # noqa: E731
    return {'strides': [int(k) for k in strides], 'var0': table(var0), 'var1': table(var1), 'cov01': table(cov01)}


@dataclasses.dataclass(frozen=True)
class GCTM:
    """Stateless: params are passed to every call. Shapes: x [B, H, D], t, s [B], cond [B, 2 obs_dim + 1].

    var0, var1, cov01: per stride (rows, in the order of `strides`) and channel, Var(x0 - line), Var(x1 - line),
    Cov(x0 - line, x1 - line) over normalized training windows. Tuples, so that a GCTM can be a static jit arg.
    """

    net: TemporalUNet
    obs_dim: int
    strides: tuple
    var0: tuple
    var1: tuple
    cov01: tuple
    prior_sigma: float  # std of the latent eps that perturbs x1
    position_freqs: int = 0  # > 0: x_t's xy enters the network also as Fourier features (position_features)
    endpoint_input: bool = True  # False: the network never sees start and goal and the line is zero (Diffuser)
    goal_input: bool = False  # without endpoint_input: the condition is passed as the caller built it (DD's CFG:
    # methods/diffuser.goal_condition puts a goal-given flag in the start's slots)
    inpaint_goal: bool = True  # the sampled baselines' last keyframe is the goal (methods/diffuser.py)
    state_only: bool = False  # the sampled baselines' loss covers the states only (methods/diffuser.py)

    def init(self, rng, horizon):
        """Network params for windows of `horizon` steps."""
        b, d = 2, self.net.out_dim
        x = jnp.zeros((b, horizon, d))
        return self.net.init(
            rng, self._net_input(x, x), jnp.ones((b,)), jnp.ones((b,)), jnp.zeros((b, 2 * self.obs_dim + 1))
        )

    def _net_input(self, scaled_residual, x_t):
        if not self.position_freqs:
            return scaled_residual
        xy = x_t[..., : min(2, self.obs_dim)]
        return jnp.concatenate([scaled_residual, position_features(xy, self.position_freqs)], axis=-1)

    def line(self, cond, horizon):
        od = self.obs_dim
        if not self.endpoint_input:
            return jnp.zeros((cond.shape[0], horizon, self.net.out_dim), cond.dtype)
        return linear_prior(cond[:, :od], cond[:, od : 2 * od], horizon, self.net.out_dim - od)

    def _net_condition(self, cond):
        """What the network is told of c: all of it, or (endpoint_input off) only the stride, or (goal_input) the
        goal-or-null layout the caller built."""
        return cond if self.endpoint_input or self.goal_input else cond.at[:, :-1].set(0.0)

    def _stride_rows(self, cond):
        """Index of each sample's stride in `strides`, from the condition's log2(stride) / 5."""
        log_k = jnp.log2(jnp.asarray(self.strides, jnp.float32))
        return jnp.argmin(jnp.abs(5.0 * cond[:, -1:] - log_k[None, :]), axis=1)

    def g(self, params, x_t, t, s, cond):
        line = self.line(cond, x_t.shape[1])
        rows = self._stride_rows(cond)
        pick = lambda table: jnp.asarray(table, jnp.float32)[rows][:, None, :]  # noqa: E731  [B, 1, D]
        c_in, c_skip, c_out = preconditioning(t[:, None, None], pick(self.var0), pick(self.var1), pick(self.cov01))
        r_t = x_t - line
        f = self.net.apply(params, self._net_input(c_in * r_t, x_t), t, s, self._net_condition(cond))
        return line + c_skip * r_t + c_out * f

    def G(self, params, x_t, t, s, cond):
        return G_from_g(x_t, t, s, self.g(params, x_t, t, s, cond))

    def denoiser(self, params, cond):
        """x, t -> g(x, t, t; c): the FM ODE's x0-prediction, for the teacher's Heun steps."""
        return lambda x, t: self.g(params, x, t, t, cond)


def _table(stats, key, n_strides, dim):
    table = np.asarray(stats[key], np.float64)
    if table.shape != (n_strides, dim):
        raise ValueError(f'preconditioning stats {key!r} has shape {table.shape}, expected {(n_strides, dim)}')
    return tuple(tuple(float(v) for v in row) for row in table)


def make_gctm(model_config, obs_dim, out_dim, stats):
    if 'strides' not in stats:
        from mcplanner.errors import UserError

        raise UserError(
            'this checkpoint holds scalar preconditioning stats from an older MCPlanner; retrain it '
            '(`mcplanner train DATASET --workdir NEW_DIR`)'
        )
    net = TemporalUNet(
        out_dim=out_dim,
        width=model_config.width,
        channel_mults=tuple(model_config.channel_mults),
        kernel=model_config.kernel,
        emb_dim=model_config.emb_dim,
    )
    strides = tuple(int(k) for k in stats['strides'])
    return GCTM(
        net=net,
        obs_dim=int(obs_dim),
        strides=strides,
        var0=_table(stats, 'var0', len(strides), out_dim),
        var1=_table(stats, 'var1', len(strides), out_dim),
        cov01=_table(stats, 'cov01', len(strides), out_dim),
        prior_sigma=float(model_config.prior_sigma),
        position_freqs=int(model_config.position_freqs),
        endpoint_input=bool(model_config.endpoint_input),
        goal_input=bool(model_config.goal_input) and not model_config.endpoint_input,
        inpaint_goal=bool(model_config.inpaint_goal),
        state_only=bool(model_config.state_only),
    )
