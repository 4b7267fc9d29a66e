"""Diffuser (Janner et al., 2022) on the shared backbone, and the model the other sampled baselines (DD,
DiffuserLite, DV) build on: whole windows, start and goal given by inpainting or guidance, an iterative sampler.

Here the model is the GCTM's U-Net and preconditioning with model.endpoint_input off: the network is told only the
window's stride, and the prior is N(0, sigma^2 I) with no line through start and goal. It predicts x0 (Diffuser's
maze setting, predict_epsilon off) on the flow-matching path x_t = (1 - t) x0 + t x1 with t ~ U(0, 1), and samples
by Euler steps of that path's ODE. As in Diffuser, the known states are written into x_t before every network call,
in training and in sampling: the first keyframe's states are the start, the last keyframe's the goal.

The variants (gctm/model.GCTM's flags, from model.*):
  - state_only (DD, DiffuserLite, DV): the data's actions are zeroed (the network never sees them) and the loss
    covers the state channels; the actions come from the inverse-dynamics model (methods/inverse_dynamics.py).
  - goal_input without inpaint_goal (DD): the goal enters the network as a condition, withheld from a fraction
    train.goal_dropout of the windows, and sampling mixes the two predictions by classifier-free guidance,
    null + w (goal - null) (Ho & Salimans, 2022, on the x0 prediction: for a fixed x_t it is the same mix as on
    the noise). Only the start is inpainted.
"""

import jax
import jax.numpy as jnp

from mcplanner.gctm.losses import squared_error
from mcplanner.gctm.model import condition
from mcplanner.gctm.prior import interpolate
from mcplanner.methods.flow_matching import euler_sample


def inpaint(x, start, goal=None):
    """x [B, H, D] with the first keyframe's states set to start [B, obs] and (given a goal) the last's to goal."""
    od = start.shape[-1]
    x = x.at[:, 0, :od].set(start)
    return x if goal is None else x.at[:, -1, :od].set(goal)


def goal_condition(cond, obs_dim, given):
    """DD's network condition from c = (start, goal, stride) [B, 2 obs + 1] and given [B] bool: a goal-given flag in
    the start's slots (the start is inpainted instead), the goal where given, zeros where not (the null condition:
    a real goal always comes with the flag), the stride."""
    g = given.astype(cond.dtype)[:, None]
    flag = jnp.broadcast_to(g, (cond.shape[0], obs_dim))
    return jnp.concatenate([flag, g * cond[:, obs_dim : 2 * obs_dim], cond[:, -1:]], axis=-1)


def _known(gctm, start, goal):
    return lambda x: inpaint(x, start, goal if gctm.inpaint_goal else None)


def _net_condition(gctm, cond, given):
    return goal_condition(cond, gctm.obs_dim, given) if gctm.goal_input else cond


def loss(gctm, params, batch, rng, goal_dropout=0.0):
    """(total, terms): the x0-prediction error on inpainted noisy windows (per-sample sums over the state channels
    of a state-only model, all channels otherwise; batch mean)."""
    actions = jnp.zeros_like(batch['actions']) if gctm.state_only else batch['actions']  # never seen, never fit
    x0 = jnp.concatenate([batch['states'], actions], axis=-1)
    k_eps, k_t = jax.random.split(rng)
    x1 = gctm.prior_sigma * jax.random.normal(k_eps, x0.shape)
    t = jax.random.uniform(k_t, (x0.shape[0],))
    given = jax.random.uniform(jax.random.fold_in(rng, 2), (x0.shape[0],)) >= goal_dropout
    cond = _net_condition(gctm, condition(batch['start'], batch['goal'], batch['stride']), given)
    x_t = _known(gctm, batch['start'], batch['goal'])(interpolate(x0, x1, t))
    channels = gctm.obs_dim if gctm.state_only else x0.shape[-1]
    pred = gctm.g(params, x_t, t, t, cond)
    fm = squared_error(pred[..., :channels], x0[..., :channels]).mean()
    return fm, {'loss': fm, 'fm_loss': fm}


def denoiser(gctm, params, cond, guidance=1.0):
    """x, t -> x0 estimate for c = (start, goal, stride): the model's own, or (goal_input) the guided mix of its
    goal-given and null predictions, both in one network call."""
    if not gctm.goal_input:
        return gctm.denoiser(params, cond)
    b = cond.shape[0]
    both_cond = jnp.concatenate(
        [goal_condition(cond, gctm.obs_dim, jnp.ones(b, bool)), goal_condition(cond, gctm.obs_dim, jnp.zeros(b, bool))]
    )

    def guided(x, t):
        two = lambda a: jnp.concatenate([a, a])  # noqa: E731
        pred = gctm.g(params, two(x), two(t), two(t), both_cond)
        goal, null = pred[:b], pred[b:]
        return null + guidance * (goal - null)

    return guided


def sample(gctm, params, x1, cond, start, goal, steps, guidance=1.0):
    """x1 [B, H, D] (prior noise) -> x0 [B, H, D] in `steps` Euler steps from t = 1 to 0, inpainting the start (and
    the goal, with inpaint_goal) [B, obs] before each network call and once more at the end."""
    return euler_sample(denoiser(gctm, params, cond, guidance), x1, steps, known=_known(gctm, start, goal))
