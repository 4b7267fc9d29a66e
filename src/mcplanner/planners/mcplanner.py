"""MCPlanner inference (Sec. 4.2, Alg. 2), batched over queries and candidates.

For B queries (start, goal, stride) and N latent codes each:
  1. x1 = prior(start, goal) + eps_n.
  2. Coarse: x_{t_k} = G(x1, 1, t_k; c) for every coarse time in one batched call (Eq. 16).
  3. Fine: x_{k,j} = G(x_{t_k}, t_k, t'_j; c) for fine times inside every interval, one batched call (Eq. 17).
     The chain's last interval ends at t = 0: that endpoint is the candidate's plan tau_n. It depends on x1 only
     through G(G(x1, 1, t_{K-1}), t_{K-1}, 0), so candidates are scored with those two calls, and the whole
     hierarchy (all coarse and fine queries) is computed once, for the chosen candidate: the same plans, at a
     fraction of the cost. planner.endpoint = 'jump' scores G(x1, 1, 0) instead, one call (see final_plan).
  4. Score s_n = ||s_T - s_goal||^2 - beta * v_n, with v_n the critic's value of the plan: the feasibility of
     its consecutive keyframes (mean of V(tau_j, tau_{j+1}), about -stride where a step is feasible, far lower
     through a wall). With `progress_at` = j (the dense level with planner.dense_value = 'progress'),
     V(tau_j, goal) is added: where the executed part of the plan ends, so that a candidate that moves beats
     one that dawdles to the same endpoint. With routing.avoid_jumps, a plan entering a teleporter gamble scores
     routing/hazards.PENALTY worse.
  5. The top m are refined by r gradient steps on eps through G (jax.grad of the terminal error), rescored
     (a refined candidate is kept where it scores better than its original), and the best of all N is returned.
Everything here works in normalized coordinates.
"""

import functools

import flax
import jax
import jax.numpy as jnp

from mcplanner.gctm.model import condition
from mcplanner.gctm.prior import linear_prior
from mcplanner.planners.routing import hazards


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


def critic_progress(pm, critic_params, states, goal, index):
    """V(tau_j, goal) for the static keyframe j = index of plans [M, H, obs] (0 without a critic)."""
    if pm.critic_net is None:
        return jnp.zeros(states.shape[0])
    return pm.critic_net.apply(critic_params, states[:, index], goal)


def score_plans(planner, plans, goal, progress_at=0):
    """Alg. 2 line 18 for plans [M, H, D] toward goals [M, obs]: (score, terminal error, critic value), each [M]."""
    pm = planner.model
    states = plans[..., : pm.obs_dim]
    err = jnp.sum((states[:, -1] - goal) ** 2, axis=-1)
    value = critic_feasibility(pm, planner.critic_params, states)
    if progress_at > 0:
        value = value + critic_progress(pm, planner.critic_params, states, goal, progress_at)
    score = err - planner.config.beta * value
    if planner.routing.discs is not None:  # routing.avoid_jumps: a plan into a gamble loses to every plan outside
        score = score + hazards.PENALTY * hazards.entered(states, planner.routing.discs)
    return score, err, value


def _candidates(planner, base, cond, goal, eps, progress_at):
    """Plans [B, n, H, D] of latents eps [B, n, H, D] and their (score, error, value), each [B, n]."""
    b, n = eps.shape[:2]
    pm, pc = planner.model, planner.config
    coarse = jnp.asarray(pc.coarse_times, jnp.float32)
    flat = jnp.repeat(base, n, axis=0) + eps.reshape(b * n, *eps.shape[2:])
    plans = final_plan(pm, planner.params, flat, jnp.repeat(cond, n, axis=0), coarse, pc.endpoint)
    scored = score_plans(planner, plans, jnp.repeat(goal, n, axis=0), progress_at)
    return plans.reshape(b, n, *plans.shape[1:]), tuple(a.reshape(b, n) for a in scored)


def _refine(planner, base, cond, goal, eps_top):
    """Alg. 2 lines 21-24: r gradient steps on the top-m latents [B, m, H, D] on the terminal error, through G."""
    b, m = eps_top.shape[:2]
    pm, pc = planner.model, planner.config
    coarse = jnp.asarray(pc.coarse_times, jnp.float32)
    base_m, cond_m, goal_m = (jnp.repeat(a, m, axis=0) for a in (base, cond, goal))

    def terminal_error(e):  # ||s_T(tau(eps)) - s_goal||^2
        p = final_plan(pm, planner.params, base_m + e.reshape(b * m, *e.shape[2:]), cond_m, coarse, pc.endpoint)
        return jnp.sum((p[:, -1, : pm.obs_dim] - goal_m) ** 2)

    for _ in range(pc.refine_steps):
        eps_top = eps_top - pc.refine_lr * jax.grad(terminal_error)(eps_top)
    return eps_top


def _keep_better(top, better, full, part):
    """full [B, N, ...] with rows `top` [B, m] replaced by part [B, m, ...] where `better` [B, m]."""
    rows = jnp.arange(full.shape[0])[:, None]
    old = full[rows, top]
    mask = better.reshape(better.shape + (1,) * (old.ndim - 2))
    return full.at[rows, top].set(jnp.where(mask, part, old))


@functools.partial(jax.jit, static_argnames=('with_hierarchy', 'progress_at'))
def plan(planner, start, goal, stride, rng, *, warm=None, progress_at=0, with_hierarchy=True):
    """Alg. 2, batched: start, goal [B, obs] (normalized), stride [B] int -> Plan.
    `warm` [B, H, D]: a latent that replaces candidate 0 (the previous decision's, so that replanning can keep
    a plan that still scores best instead of redrawing it). `progress_at` j > 0: add V(tau_j, goal), the value
    where the executed part of the plan ends. Without `with_hierarchy`, coarse_states are zeros (the dense
    level needs no pictures)."""
    pm, pc = planner.model, planner.config
    b, n, d = start.shape[0], pc.num_candidates, pm.obs_dim + pm.act_dim
    base = linear_prior(start, goal, pm.horizon, pm.act_dim)  # [B, H, D]
    cond = condition(start, goal, stride)
    eps = planner.sigma * jax.random.normal(rng, (b, n, pm.horizon, d))
    if warm is not None:
        eps = eps.at[:, 0].set(warm)
    plans, (score, err, value) = _candidates(planner, base, cond, goal, eps, progress_at)

    m = min(pc.top_m, n)
    if pc.refine_steps > 0 and m > 0:
        _, top = jax.lax.top_k(-score, m)  # [B, m]
        eps_top = _refine(planner, base, cond, goal, jnp.take_along_axis(eps, top[:, :, None, None], axis=1))
        r_plans, (r_score, r_err, r_value) = _candidates(planner, base, cond, goal, eps_top, progress_at)
        # A refined candidate replaces its original only where it scores better: a too-large step never hurts.
        better = r_score < jnp.take_along_axis(score, top, axis=1)  # [B, m]
        keep = functools.partial(_keep_better, top, better)
        plans, eps, score, err, value = map(
            keep, (plans, eps, score, err, value), (r_plans, eps_top, r_score, r_err, r_value)
        )

    rows = jnp.arange(b)
    best = jnp.argmin(score, axis=1)  # [B]
    chosen = plans[rows, best]
    if with_hierarchy:
        coarse = jnp.asarray(pc.coarse_times, jnp.float32)
        _, coarse_x = synthesize(pm, planner.params, base + eps[rows, best], cond, coarse, pc.fine_per_interval)
    else:
        coarse_x = jnp.zeros((b, len(pc.coarse_times), pm.horizon, d))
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
