"""Composition beyond one window: the critic picks a dataset state as the coarse level's goal.

A coarse plan spans at most (H - 1) * k_max environment steps (496 at H 32, stride 16), and a stitch dataset's
201-step episodes train strides up to 4 only (124 steps). A goal farther than that is beyond the model's reach in
one plan. Then the coarse level plans to a waypoint instead: among W states drawn from the training data
(routing/nodes.py), the one closest to the goal by the critic's estimated steps among those the critic deems
reachable within `reach` steps; if none is, the one that minimizes the estimated steps through it. The critic
learns by TD bootstrapping, so its distances cross episode boundaries where the model's windows cannot: a chain
of waypoints, one per decision, stitches episodes. With routing.edge > 0, "nearest the goal" is measured
along a graph of the waypoints instead of by the critic's direct estimate (routing/graph.py).
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from mcplanner.planners.routing import sight as sight_lib
from mcplanner.planners.routing import step_scale

NO_ROUTE = 1e6  # added to the critic's direct estimate where the waypoint graph connects no path to the goal
FIRST_HOPS = 16  # with a graph: the nearest waypoints (within `edge`) through which a path may leave the state


class Choice(NamedTuple):
    target: jax.Array  # [B, obs] the goal, or the waypoint the coarse level plans to
    distance: jax.Array  # [B] estimated steps to the target
    route: jax.Array  # [B] estimated steps to the goal itself (along the graph, with one; >= NO_ROUTE: no path)


def pair_steps(pm, critic_params, a, b, knots=None):
    """[n, obs] x [m, obs] -> [n, m] the critic's steps from each row of a to each row of b (normalized),
    in real steps where `knots` (routing/step_scale.py) are given."""
    n, m = a.shape[0], b.shape[0]
    steps = step_scale.critic_steps(pm, critic_params, jnp.repeat(a, m, axis=0), jnp.tile(b, (n, 1)), knots)
    return steps.reshape(n, m)


def nearest(obs, waypoints, count):
    """[B, count] indices of the waypoints nearest each state, by Euclidean distance in the normalized state
    (all dimensions: no coordinate is read as a position)."""
    d2 = jnp.sum(waypoints**2, -1)[None, :] - 2.0 * obs @ waypoints.T
    return jax.lax.top_k(-d2, count)[1]


def near_steps(pm, critic_params, obs, waypoints, knots, hop_pool):
    """(steps [B, M], indices [B, M] or None) from each state to its `hop_pool` nearest waypoints (M = hop_pool),
    or to all of them (M = W, indices None) where hop_pool is 0 (or less) or covers every waypoint."""
    w = waypoints.shape[0]
    if hop_pool <= 0 or hop_pool >= w:
        return pair_steps(pm, critic_params, obs, waypoints, knots), None
    pool = nearest(obs, waypoints, hop_pool)
    b, m = pool.shape
    near = waypoints[pool].reshape(b * m, -1)
    steps = step_scale.critic_steps(pm, critic_params, jnp.repeat(obs, m, axis=0), near, knots)
    return steps.reshape(b, m), pool


def choose(pm, critic_params, obs, goal, routing, reach, edge, to_goal=None, hop_pool=0):
    """obs, goal [B, obs] (normalized), `routing` (routing.Routing with waypoints [W, obs]) -> Choice (target,
    its steps, the goal's steps). The goal itself where it is within `reach` steps, else the reachable waypoint
    nearest the goal. With the waypoint graph (routing/graph.py: `to_goal` [B, W] each waypoint's path length to
    the goal, routing.graph [W, W] all paths), both distances are the graph's: from the state, a first hop of at
    most `edge` steps to one of its FIRST_HOPS nearest waypoints, then the graph; the critic's direct estimate is
    trusted only within `edge` steps. So a waypoint behind a wall is neither "reachable" nor "near the goal".
    routing.knots: every critic estimate in real steps (routing/step_scale.py), and so are `reach` and `edge`.
    routing.sight (routing/sight.py): the target must be in sight through the data's support; a goal out of
    sight goes through the best waypoint in sight, where one of the SIGHT_CANDIDATES best reachable ones is.
    `hop_pool` (routing.hop_pool) > 0, with the graph: the critic scores only the state's hop_pool nearest
    waypoints in the normalized state (`nearest`), the candidates for its first hop (one within `edge` steps is
    among the nearest); 0: all W, whose B x W critic calls are nearly all of a routed decision's cost."""
    waypoints, graph, knots, sight = routing.waypoints, routing.graph, routing.knots, routing.sight
    b, w = obs.shape[0], waypoints.shape[0]

    d_goal = step_scale.critic_steps(pm, critic_params, obs, goal, knots)  # [B]
    if to_goal is None:
        d_sw = pair_steps(pm, critic_params, obs, waypoints, knots)  # [B, W]
        d_wg = pair_steps(pm, critic_params, waypoints, goal, knots).T
    else:
        d_wg = to_goal
        near, pool = near_steps(pm, critic_params, obs, waypoints, knots, hop_pool)
        neg, first = jax.lax.top_k(-jnp.where(near <= edge, near, jnp.inf), min(FIRST_HOPS, near.shape[1]))
        first = first if pool is None else jnp.take_along_axis(pool, first, axis=1)  # [B, k] waypoint indices
        # Without a first hop, the critic's direct estimate (to the pool's waypoints; the rest out of reach).
        d_sw = near if pool is None else jnp.full((b, w), jnp.inf).at[jnp.arange(b)[:, None], pool].set(near)
        if sight is not None:  # a first hop out of sight is no hop
            neg = jnp.where(sight_lib.in_sight(sight, obs[:, None], waypoints[first]), neg, -jnp.inf)
        along = jnp.min(-neg[:, :, None] + graph[first], axis=1)  # [B, W] state -> first hop -> waypoint
        d_sw = jnp.where(jnp.isfinite(-neg).any(axis=1, keepdims=True), along, d_sw)  # no first hop: the critic
        via = jnp.min(d_sw + to_goal, axis=1)
        d_goal = jnp.where(d_goal <= edge, d_goal, jnp.where(jnp.isfinite(via), via, d_goal))
    reachable = d_sw <= reach
    pick = jnp.where(
        reachable.any(axis=1),
        jnp.argmin(jnp.where(reachable, d_wg, jnp.inf), axis=1),
        jnp.argmin(d_sw + d_wg, axis=1),
    )
    far = d_goal > reach
    if sight is not None:
        ranked = jnp.where(reachable, d_wg, jnp.inf)
        neg, cand = jax.lax.top_k(-ranked, min(sight_lib.SIGHT_CANDIDATES, w))  # [B, k], best first
        seen = sight_lib.in_sight(sight, obs[:, None], waypoints[cand]) & jnp.isfinite(neg)
        has = seen.any(axis=1)
        pick = jnp.where(has, cand[jnp.arange(b), jnp.argmax(seen, axis=1)], pick)
        far = far | (has & ~sight_lib.goal_in_sight(sight, obs, goal))
    target = jnp.where(far[:, None], waypoints[pick], goal)
    distance = jnp.where(far, d_sw[jnp.arange(b), pick], d_goal)
    return Choice(target, distance, d_goal)
