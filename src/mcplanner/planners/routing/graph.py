"""Distances to the goal along a graph of waypoints, for routing goals that the critic alone misjudges.

The critic's estimate is trustworthy at short range, where the data's own episodes pin it down, and optimistic
across walls far away (it rates a goal behind a wall by the straight line). So, as test-time graph search does
(TTGS, among the best published PointMaze figures), the waypoints (routing/nodes.py) become
nodes, joined where the critic puts them at most `edge` steps apart, and long distances are shortest paths: a
path can only cross a wall through a chain of short, believable hops. Built once per evaluation (W^2 critic
calls, Dijkstra from every node); the distance from every waypoint to each episode's goal is computed once at
its reset (the goal is fixed); routing/target.py then picks, at every decision, the reachable waypoint with
the shortest graph distance to the goal.
"""

import jax
import numpy as np
from scipy.sparse.csgraph import csgraph_from_dense, shortest_path

from mcplanner.planners.routing import sight as sight_lib
from mcplanner.planners.routing.target import NO_ROUTE, pair_steps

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


def out_of_sight(steps, a, b, edge, sight, chunk=65536, to_goal=False):
    """`steps` [n, m] with the pairs within `edge` whose segment a_i -> b_j (normalized) leaves the data's
    support (routing/sight.py) set to inf; unchanged without `sight`. Only the short pairs are checked; with
    `to_goal`, b's rows are goals (sight.goal_in_sight)."""
    if sight is None:
        return steps
    check = sight_lib.goal_in_sight if to_goal else sight_lib.in_sight
    i, j = np.nonzero(steps <= edge)
    a, b = np.asarray(a, np.float32), np.asarray(b, np.float32)
    seen = np.concatenate(
        [np.asarray(check(sight, a[i[k : k + chunk]], b[j[k : k + chunk]])) for k in range(0, len(i), chunk)]
        or [np.zeros(0, bool)]
    )
    steps = steps.copy()
    steps[i[~seen], j[~seen]] = np.inf
    return steps


def graph_distances(pm, critic_params, waypoints, edge, knots=None, sight=None):
    """All-pairs shortest paths [W, W] (steps) over the waypoints, joined where the critic says <= edge steps
    (given `sight`, only hops in sight through the data's support)."""
    steps = pairwise_steps(pm, critic_params, waypoints, waypoints, knots=knots)
    np.fill_diagonal(steps, np.inf)
    steps = out_of_sight(steps, waypoints, waypoints, edge, sight)
    weights = np.where(steps <= edge, np.maximum(steps, 1e-3), np.inf)  # a zero weight would read as "no edge"
    dist = shortest_path(csgraph_from_dense(weights, null_value=np.inf), method='D', directed=True)
    return dist.astype(np.float32)


def distance_to_goals(pm, critic_params, waypoints, paths, goals, edge, chunk=8, knots=None, sight=None):
    """[E, W] steps from every waypoint to each goal: the graph's path to a waypoint within `edge` steps of the
    goal, then that last hop. A waypoint with no such path ranks behind every connected one, by the critic's
    direct estimate (NO_ROUTE steps more). Given `sight`, the last hop must be in sight through the data's
    support (its last sight.goal_slack units excepted)."""
    direct = pairwise_steps(pm, critic_params, waypoints, goals, knots=knots)  # [W, E]
    hop = out_of_sight(direct, waypoints, goals, edge, sight, to_goal=True)
    last = np.where(hop <= edge, hop, np.inf).T  # [E, W]
    out = np.empty_like(last)
    for i in range(0, len(last), chunk):  # min-plus product paths (x) last, a few goals at a time
        out[i : i + chunk] = np.min(paths[None, :, :] + last[i : i + chunk, None, :], axis=-1)
    return np.where(np.isfinite(out), out, NO_ROUTE + direct.T).astype(np.float32)
