"""Diffuser (Janner et al., 2022) on the shared backbone: one model over whole state-action windows, start and goal
given only by inpainting, and an iterative sampler.

Here the model is the GCTM's U-Net and preconditioning with model.endpoint_input off: the network is told only the
window's stride, and the prior is N(0, sigma^2 I) with no line through start and goal. It predicts x0 (Diffuser's
maze setting, predict_epsilon off) on the flow-matching path x_t = (1 - t) x0 + t x1 with t ~ U(0, 1), and samples
by Euler steps of that path's ODE. As in Diffuser, the known states are written into x_t before every network call,
in training and in sampling: the first keyframe's states are the start, the last keyframe's the goal.
"""

import jax
import jax.numpy as jnp

from mcplanner.gctm.losses import squared_error
from mcplanner.gctm.model import condition
from mcplanner.gctm.prior import interpolate
from mcplanner.methods.flow_matching import euler_sample


def inpaint(x, start, goal):
    """x [B, H, D] with the first keyframe's states set to start [B, obs] and the last keyframe's to goal."""
    od = start.shape[-1]
    return x.at[:, 0, :od].set(start).at[:, -1, :od].set(goal)


def loss(gctm, params, batch, rng):
    """(total, terms): the x0-prediction error on inpainted noisy windows (per-sample sums, batch mean)."""
    x0 = jnp.concatenate([batch['states'], batch['actions']], axis=-1)
    k_eps, k_t = jax.random.split(rng)
    x1 = gctm.prior_sigma * jax.random.normal(k_eps, x0.shape)
    t = jax.random.uniform(k_t, (x0.shape[0],))
    cond = condition(batch['start'], batch['goal'], batch['stride'])
    x_t = inpaint(interpolate(x0, x1, t), batch['start'], batch['goal'])
    fm = squared_error(gctm.g(params, x_t, t, t, cond), x0).mean()
    return fm, {'loss': fm, 'fm_loss': fm}


def sample(gctm, params, x1, cond, start, goal, steps):
    """x1 [B, H, D] (prior noise) -> x0 [B, H, D] in `steps` Euler steps (`steps` network calls) from t = 1 to 0,
    inpainting start and goal [B, obs] before each call and once more at the end."""
    return euler_sample(gctm, params, x1, cond, steps, known=lambda x: inpaint(x, start, goal))
