"""MCPlanner inference (Sec. 4.2, Alg. 2), batched over queries and candidates.

For B queries (start, goal, stride) and N latent codes each:
  1. x1 = prior(start, goal) + eps_n.
  2. Coarse: x_{t_k} = G(x1, 1, t_k; c) for every coarse time in one batched call (Eq. 16).
  3. Fine: x_{k,j} = G(x_{t_k}, t_k, t'_j; c) for fine times inside every interval, one batched call (Eq. 17).
     The chain's last interval ends at t = 0: that endpoint is the candidate's plan tau_n. It depends on x1 only
     through G(G(x1, 1, t_{K-1}), t_{K-1}, 0), so candidates are scored with those two calls, and the whole
     hierarchy (all coarse and fine queries) is computed once, for the chosen candidate: the same plans, at a
     fraction of the cost. planner.endpoint = 'jump' scores G(x1, 1, 0) instead, one call (see final_plan).
  4. Score s_n = ||s_T - s_goal||^2 - beta * v_n, with v_n the critic's value of the plan: by default the
     feasibility of its consecutive keyframes (mean of V(tau_j, tau_{j+1}), about -stride where a step is
     feasible, far lower through a wall); given `value_at` = j, the value of passing through keyframe j,
     V(start, tau_j) + V(tau_j, goal) (minus the estimated steps of start -> tau_j -> goal), which ranks the
     subgoal that the hierarchy will actually use. With `progress_at` = j (the dense level with
     planner.dense_value = 'progress'), V(tau_j, goal) is added: where the executed part of the plan ends, so
     that a candidate that moves beats one that dawdles to the same endpoint.
  5. The top m are refined by r gradient steps on eps through G (jax.grad of the terminal error), rescored
     (a refined candidate is kept where it scores better than its original), and the best of all N is returned.
Everything here works in normalized coordinates.
"""

import dataclasses
import functools

import flax
import jax
import jax.numpy as jnp

from mcplanner.control import hazards as hazard_lib
from mcplanner.gctm.model import condition
from mcplanner.gctm.prior import linear_prior


@flax.struct.dataclass
class Plan:
    states: jnp.ndarray  # [B, H, obs_dim] the chosen plan's states (normalized)
    actions: jnp.ndarray  # [B, H, act_dim] its actions (normalized)
    coarse_states: jnp.ndarray  # [B, K, H, obs_dim] the coarse queries x_{t_k} of the chosen candidate
    score: jnp.ndarray  # [B] its final score (lower is better)
    terminal_error: jnp.ndarray  # [B]
    value: jnp.ndarray  # [B] the critic term v_n
    candidate_scores: jnp.ndarray  # [B, N] scores of all candidates after refinement
    eps: jnp.ndarray  # [B, H, D] the chosen candidate's latent (after refinement), for warm starts


@dataclasses.dataclass(frozen=True)
class PlannerModel:
    """The parts of a trained run that planning needs (hashable statics + param pytrees passed separately)."""

    gctm: object
    critic_net: object | None
    obs_dim: int
    act_dim: int
    horizon: int
    discount: float


def _fine_times(coarse, per_interval):
    """[K, F] fine times inside each interval (t_{k+1}, t_k], the last of each = t_{k+1}."""
    starts = jnp.concatenate([jnp.ones(1), coarse[:-1]])
    frac = jnp.arange(1, per_interval + 1) / per_interval
    return starts[:, None] + (coarse - starts)[:, None] * frac[None, :]


def synthesize(pm, params, x1, cond, coarse, per_interval):
    """x1 [M, H, D] -> (plan [M, H, D], coarse states [M, K, H, D]). Eq. 16 and Eq. 17, each one batched call."""
    m, k = x1.shape[0], coarse.shape[0]
    rep = lambda a: jnp.repeat(a, k, axis=0)  # noqa: E731  (sample-major: [m0k0, m0k1, ...])
    t_k = jnp.tile(coarse, m)
    xk = pm.gctm.G(params, rep(x1), jnp.ones(m * k), t_k, rep(cond)).reshape(m, k, *x1.shape[1:])
    # Fine synthesis from each coarse state x_{t_k} into its interval (t_{k+1}, t_k]: start points are
    # x1 for the first interval, then x_{t_1}, ..., x_{t_{K-1}}.
    fine_t = _fine_times(coarse, per_interval)  # [K, F]
    starts = jnp.concatenate([x1[:, None], xk[:, :-1]], axis=1)  # [M, K, H, D]
    start_t = jnp.concatenate([jnp.ones(1), coarse[:-1]])
    f = fine_t.shape[1]
    xs = jnp.repeat(starts.reshape(m * k, *x1.shape[1:]), f, axis=0)
    ts = jnp.repeat(jnp.tile(start_t, m), f)
    ss = jnp.tile(fine_t.reshape(-1), m)
    cs = jnp.repeat(cond, k * f, axis=0)
    fine = pm.gctm.G(params, xs, ts, ss, cs).reshape(m, k, f, *x1.shape[1:])
    return fine[:, -1, -1], xk


def final_plan(pm, params, x1, cond, coarse, endpoint='chain'):
    """The plan as a function of x1 alone (for refinement gradients). 'chain': G(G(x1, 1, t_{K-1}), t_{K-1}, 0),
    the last interval of Alg. 2's chain; 'jump': G(x1, 1, 0), the same point for a consistent model (G's
    defining property) at half the sequential network evaluations."""
    m = x1.shape[0]
    if endpoint == 'jump':
        return pm.gctm.G(params, x1, jnp.ones((m,)), jnp.zeros((m,)), cond)
    t_prev = jnp.full((m,), coarse[-2]) if coarse.shape[0] > 1 else jnp.ones((m,))
    x_prev = pm.gctm.G(params, x1, jnp.ones((m,)), t_prev, cond)
    return pm.gctm.G(params, x_prev, t_prev, jnp.full((m,), coarse[-1]), cond)


def critic_feasibility(pm, critic_params, states):
    """Mean V(tau_j, tau_{j+1}) over consecutive keyframes [M, H, obs] -> [M] (0 without a critic)."""
    if pm.critic_net is None:
        return jnp.zeros(states.shape[0])
    a = states[:, :-1].reshape(-1, states.shape[-1])
    b = states[:, 1:].reshape(-1, states.shape[-1])
    return pm.critic_net.apply(critic_params, a, b).reshape(states.shape[0], -1).mean(-1)


def critic_via_keyframe(pm, critic_params, states, start, goal, index):
    """V(start, tau_j) + V(tau_j, goal) for keyframe j = index [M] of plans [M, H, obs] (0 without a critic)."""
    if pm.critic_net is None:
        return jnp.zeros(states.shape[0])
    key = states[jnp.arange(states.shape[0]), index]
    return pm.critic_net.apply(critic_params, start, key) + pm.critic_net.apply(critic_params, key, goal)


def critic_progress(pm, critic_params, states, goal, index):
    """V(tau_j, goal) for the static keyframe j = index of plans [M, H, obs] (0 without a critic)."""
    if pm.critic_net is None:
        return jnp.zeros(states.shape[0])
    return pm.critic_net.apply(critic_params, states[:, index], goal)


def _score(pm, critic_params, plans, start, goal, beta, value_at, progress_at=0, discs=None):
    states = plans[..., : pm.obs_dim]
    err = jnp.sum((states[:, -1] - goal) ** 2, axis=-1)
    if value_at is None:
        value = critic_feasibility(pm, critic_params, states)
    else:
        value = critic_via_keyframe(pm, critic_params, states, start, goal, value_at)
    if progress_at > 0:
        value = value + critic_progress(pm, critic_params, states, goal, progress_at)
    score = err - beta * value
    if discs is not None:  # planner.avoid_jumps: a plan into a gamble loses to every plan that stays out
        score = score + hazard_lib.PENALTY * hazard_lib.entered(states, discs)
    return score, err, value


@functools.partial(jax.jit, static_argnames=('pm', 'pc', 'sigma', 'with_hierarchy', 'progress_at'))
def plan(
    pm,
    params,
    critic_params,
    start,
    goal,
    stride,
    rng,
    *,
    pc,
    sigma,
    with_hierarchy=True,
    value_at=None,
    warm=None,
    progress_at=0,
    discs=None,
):
    """Batched planning: start, goal [B, obs] (normalized), stride [B] int -> Plan. `pc`: PlannerConfig.
    Without `with_hierarchy`, coarse_states are left as zeros (the dense level of control needs no pictures).
    `value_at` [B] int: score the critic's value through that keyframe instead of the hops' feasibility.
    `progress_at` j > 0 (static): add V(tau_j, goal), the value where the executed part of the plan ends.
    `warm` [B, H, D]: a latent that replaces candidate 0 (the previous decision's, so that replanning can keep
    a plan that still scores best instead of redrawing it). `discs` (control/hazards.py): plans that enter one
    score hazards.PENALTY worse."""
    b, n = start.shape[0], pc.num_candidates
    d = pm.obs_dim + pm.act_dim
    coarse = jnp.asarray(pc.coarse_times, jnp.float32)
    base = linear_prior(start, goal, pm.horizon, pm.act_dim)  # [B, H, D]
    cond = condition(start, goal, stride)
    eps = sigma * jax.random.normal(rng, (b, n, pm.horizon, d))
    if warm is not None:
        eps = eps.at[:, 0].set(warm)
    base_n = jnp.repeat(base, n, axis=0)
    cond_n = jnp.repeat(cond, n, axis=0)
    goal_n, start_n = jnp.repeat(goal, n, axis=0), jnp.repeat(start, n, axis=0)
    at_n = None if value_at is None else jnp.repeat(value_at, n, axis=0)
    plans = final_plan(pm, params, base_n + eps.reshape(b * n, pm.horizon, d), cond_n, coarse, pc.endpoint)
    score, err, value = (
        a.reshape(b, n) for a in _score(pm, critic_params, plans, start_n, goal_n, pc.beta, at_n, progress_at, discs)
    )
    plans = plans.reshape(b, n, pm.horizon, d)

    m = min(pc.top_m, n)
    if pc.refine_steps > 0 and m > 0:
        _, top = jax.lax.top_k(-score, m)  # [B, m]
        eps_top = jnp.take_along_axis(eps, top[:, :, None, None], axis=1)
        base_m, cond_m = jnp.repeat(base, m, axis=0), jnp.repeat(cond, m, axis=0)
        goal_m, start_m = jnp.repeat(goal, m, axis=0), jnp.repeat(start, m, axis=0)
        at_m = None if value_at is None else jnp.repeat(value_at, m, axis=0)

        def terminal_error(e):  # Alg. 2 line 23: ||s_T(tau(eps)) - s_goal||^2, through G
            p = final_plan(pm, params, base_m + e.reshape(b * m, *e.shape[2:]), cond_m, coarse, pc.endpoint)
            return jnp.sum((p[:, -1, : pm.obs_dim] - goal_m) ** 2)

        for _ in range(pc.refine_steps):
            eps_top = eps_top - pc.refine_lr * jax.grad(terminal_error)(eps_top)
        ref_plans = final_plan(pm, params, base_m + eps_top.reshape(b * m, pm.horizon, d), cond_m, coarse, pc.endpoint)
        r_score, r_err, r_value = (
            a.reshape(b, m)
            for a in _score(pm, critic_params, ref_plans, start_m, goal_m, pc.beta, at_m, progress_at, discs)
        )
        # A refined candidate replaces its original only where it scores better: a too-large step never hurts.
        better = r_score < jnp.take_along_axis(score, top, axis=1)  # [B, m]
        rows = jnp.arange(b)[:, None]

        def put(full, part):
            old = full[rows, top]
            mask = better.reshape(better.shape + (1,) * (old.ndim - 2))
            return full.at[rows, top].set(jnp.where(mask, part, old))

        plans = put(plans, ref_plans.reshape(b, m, pm.horizon, d))
        eps = put(eps, eps_top)
        score, err, value = put(score, r_score), put(err, r_err), put(value, r_value)

    best = jnp.argmin(score, axis=1)  # [B]
    rows = jnp.arange(b)
    chosen = plans[rows, best]
    if with_hierarchy:
        _, coarse_x = synthesize(pm, params, base + eps[rows, best], cond, coarse, pc.fine_per_interval)
    else:
        coarse_x = jnp.zeros((b, coarse.shape[0], pm.horizon, d))
    return Plan(
        states=chosen[..., : pm.obs_dim],
        actions=chosen[..., pm.obs_dim :],
        coarse_states=coarse_x[..., : pm.obs_dim],
        score=score[rows, best],
        terminal_error=err[rows, best],
        value=value[rows, best],
        candidate_scores=score,
        eps=eps[rows, best],
    )


def planner_model(trained):
    """PlannerModel of a TrainedModel (mcplanner.training.components.load_trained)."""
    return PlannerModel(
        gctm=trained.gctm,
        critic_net=trained.critic_net,
        obs_dim=trained.obs_dim,
        act_dim=trained.act_dim,
        horizon=trained.config.model.horizon,
        discount=trained.config.critic.discount,
    )
