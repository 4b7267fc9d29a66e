"""The sampled baselines' plan for one level of the decision (Diffuser, DD, DiffuserLite, DV: their settings in
configs.METHOD_DEFAULTS): N windows sampled with the start (and goal) inpainted and, for DD, guided toward the
goal (methods/diffuser.py), scored as MCPlanner's candidates are, the best kept. With one sample (Diffuser, DD) the
score is only reported. No latent refinement and no hierarchy of queries. A state-only model's actions are its
inverse-dynamics model's between consecutive planned keyframes (the closed loop executes them from the observed
state instead: planners/closed_loop.py)."""

import functools

import jax
import jax.numpy as jnp

from mcplanner.gctm.model import condition
from mcplanner.methods import diffuser
from mcplanner.planners.mcplanner import Plan, score_plans


def inverse_actions(planner, states, stride):
    """[B, H, act] actions f(s_j, s_{j+1}, stride) between consecutive keyframes of plans [B, H, obs] (the last
    keyframe repeats its predecessor's); a gap beyond inverse.max_gap is clipped to it."""
    pm = planner.model
    b, h, od = states.shape
    gap = jnp.minimum(jnp.repeat(stride, h - 1), pm.inverse_net.max_gap)
    a = pm.inverse_net.apply(
        planner.inverse_params, states[:, :-1].reshape(-1, od), states[:, 1:].reshape(-1, od), gap
    ).reshape(b, h - 1, -1)
    return jnp.concatenate([a, a[:, -1:]], axis=1)


@functools.partial(jax.jit, static_argnames=('with_hierarchy', 'progress_at'))
def plan(planner, start, goal, stride, rng, *, warm=None, progress_at=0, with_hierarchy=True):
    """The verb of mcplanner.plan: start, goal [B, obs] (normalized), stride [B] -> Plan. `warm` [B, H, D] is the
    prior noise of candidate 0 (the previous decision's); `with_hierarchy` is accepted and has nothing to add."""
    del with_hierarchy
    pm, pc = planner.model, planner.config
    b, n, h, d = start.shape[0], pc.num_candidates, pm.horizon, pm.obs_dim + pm.act_dim
    x1 = planner.sigma * jax.random.normal(rng, (b, n, h, d))
    if warm is not None:
        x1 = x1.at[:, 0].set(warm)
    rep = lambda a: jnp.repeat(a, n, axis=0)  # noqa: E731
    cond = condition(start, goal, stride)
    flat = diffuser.sample(
        pm.gctm, planner.params, x1.reshape(b * n, h, d), rep(cond), rep(start), rep(goal), pc.sample_steps, pc.guidance
    )
    score, err, value = (a.reshape(b, n) for a in score_plans(planner, flat, rep(goal), progress_at))
    plans = flat.reshape(b, n, h, d)
    rows, best = jnp.arange(b), jnp.argmin(score, axis=1)
    chosen = plans[rows, best]
    states = chosen[..., : pm.obs_dim]
    actions = chosen[..., pm.obs_dim :] if pm.inverse_net is None else inverse_actions(planner, states, stride)
    return Plan(
        states=states,
        actions=actions,
        coarse_states=jnp.zeros((b, len(pc.coarse_times), h, pm.obs_dim), chosen.dtype),
        score=score[rows, best],
        terminal_error=err[rows, best],
        value=value[rows, best],
        candidate_scores=score,
        eps=x1[rows, best],
    )
