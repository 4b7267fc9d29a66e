"""Distances to the goal along a graph of waypoints, for routing goals that the critic alone misjudges.

The critic's estimate is trustworthy at short range, where the data's own episodes pin it down, and optimistic
across walls far away (it rates a goal behind a wall by the straight line). So, as test-time graph search does
(TTGS, the best published PointMaze figures in ../shared/REFERENCE.md), the waypoints (data/waypoints.py) become
nodes, joined where the critic puts them at most `edge` steps apart, and long distances are shortest paths: a
path can only cross a wall through a chain of short, believable hops. Built once per evaluation (W^2 critic
calls, Dijkstra from every node); the distance from every waypoint to each episode's goal is computed once at
its reset (the goal is fixed); control/waypoints.py then picks, at every decision, the reachable waypoint with
the shortest graph distance to the goal.
"""

import jax
import numpy as np
from scipy.sparse.csgraph import csgraph_from_dense, shortest_path

from mcplanner.control import sight as sight_lib
from mcplanner.control.waypoints import pair_steps

UNCONNECTED = 1e6  # added to the direct estimate of waypoints the graph does not connect to a goal


_steps_block = jax.jit(pair_steps, static_argnames=('pm',))


def pairwise_steps(pm, critic_params, a, b, chunk=128, knots=None):
    """Critic steps [len(a), len(b)] (normalized inputs; real steps with `knots`), in row chunks so memory stays
    at chunk * len(b)."""
    a = np.asarray(a, np.float32)
    pad = (-len(a)) % chunk  # one compiled shape for every chunk
    a_p = np.concatenate([a, np.repeat(a[:1], pad, axis=0)]) if pad else a
    block = lambda i: np.asarray(_steps_block(pm, critic_params, a_p[i : i + chunk], b, knots))  # noqa: E731
    rows = [block(i) for i in range(0, len(a_p), chunk)]
    return np.concatenate(rows)[: len(a)]


def travel_bound(steps, a_xy, b_xy, max_step):
    """`steps` [n, m] raised to at least the steps that raw xy a [n, 2] -> b [m, 2] takes at `max_step` per step
    (None: unchanged). The critic's short-range estimates scatter, and a shortest path picks the low ones: on
    teleport-navigate a 0.6-unit hop (3 real steps) came out at 1, and a route of ~90 real steps at 30. Through
    a teleporter the critic's distance is short too; a walk covers no such distance in `edge` steps."""
    if max_step is None:
        return steps
    dist = np.linalg.norm(np.asarray(a_xy)[:, None, :2] - np.asarray(b_xy)[None, :, :2], axis=-1)
    return np.maximum(steps, dist / max_step)


def out_of_sight(steps, a, b, edge, sight, chunk=65536):
    """`steps` [n, m] with the pairs within `edge` whose segment a_i -> b_j (normalized) leaves the data's
    support (control/sight.py) set to inf; unchanged without `sight`. Only the short pairs are checked."""
    if sight is None:
        return steps
    i, j = np.nonzero(steps <= edge)
    a, b = np.asarray(a, np.float32), np.asarray(b, np.float32)
    seen = np.concatenate(
        [
            np.asarray(sight_lib.in_sight(sight, a[i[k : k + chunk]], b[j[k : k + chunk]]))
            for k in range(0, len(i), chunk)
        ]
        or [np.zeros(0, bool)]
    )
    steps = steps.copy()
    steps[i[~seen], j[~seen]] = np.inf
    return steps


def graph_distances(pm, critic_params, waypoints, edge, knots=None, xy=None, max_step=None, sight=None):
    """All-pairs shortest paths [W, W] (steps) over the waypoints, joined where the critic says <= edge steps
    (given their raw `xy` and `max_step`, each hop at least travel_bound's steps; given `sight`, only hops in
    sight through the data's support)."""
    steps = pairwise_steps(pm, critic_params, waypoints, waypoints, knots=knots)
    if xy is not None:
        steps = travel_bound(steps, xy, xy, max_step)
    np.fill_diagonal(steps, np.inf)
    steps = out_of_sight(steps, waypoints, waypoints, edge, sight)
    weights = np.where(steps <= edge, np.maximum(steps, 1e-3), np.inf)  # a zero weight would read as "no edge"
    dist = shortest_path(csgraph_from_dense(weights, null_value=np.inf), method='D', directed=True)
    return dist.astype(np.float32)


def distance_to_goals(
    pm,
    critic_params,
    waypoints,
    paths,
    goals,
    edge,
    chunk=8,
    knots=None,
    xy=None,
    goal_xy=None,
    max_step=None,
    sight=None,
):
    """[E, W] steps from every waypoint to each goal: the graph's path to a waypoint within `edge` steps of the
    goal, then that last hop (bounded like the graph's edges, given raw `xy`, `goal_xy` and `max_step`). A
    waypoint with no such path ranks behind every connected one, by the critic's direct estimate (1e6 steps
    more). Given `sight`, the last hop must be in sight through the data's support."""
    direct = pairwise_steps(pm, critic_params, waypoints, goals, knots=knots)  # [W, E]
    hop = direct if xy is None else travel_bound(direct, xy, goal_xy, max_step)
    hop = out_of_sight(hop, waypoints, goals, edge, sight)
    last = np.where(hop <= edge, hop, np.inf).T  # [E, W]
    out = np.empty_like(last)
    for i in range(0, len(last), chunk):  # min-plus product paths (x) last, a few goals at a time
        out[i : i + chunk] = np.min(paths[None, :, :] + last[i : i + chunk, None, :], axis=-1)
    return np.where(np.isfinite(out), out, UNCONNECTED + direct.T).astype(np.float32)
