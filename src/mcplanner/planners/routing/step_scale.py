"""The critic's steps in real environment steps, for the waypoint graph's edges and reach.

The expectile critic is optimistic, most at short range: on PointMaze medium it puts states 2 / 4 / 8 steps
apart in one episode at 0.37 / 1.22 / 3.88 steps (docs/DESIGN.md). The waypoint graph sums such short hops, so its
path lengths would come out a third to a quarter of real ones and shortest paths would prefer chains of tiny hops.
A monotone map fitted on pairs of training states a known number of steps apart fixes the unit: knot j is (the
critic's median steps over pairs k_j apart, k_j); between knots it interpolates, beyond the last it adds steps one
to one, below the first it gives k_1. Then routing.edge and routing.reach are in real steps.
"""

import jax.numpy as jnp
import numpy as np

from mcplanner.data import files
from mcplanner.errors import UserError
from mcplanner.networks.critic import steps_to_goal

OFFSETS = (1, 2, 4, 8, 16, 31)  # short range, where an expert's k steps are close to the shortest path
PER_OFFSET = 512


def draw_pairs(observations, terminals, offsets=OFFSETS, per_offset=PER_OFFSET, seed=0):
    """(a [P, obs], b [P, obs], k [P]): b is k steps after a in the same episode (raw units)."""
    obs = np.asarray(observations, np.float32)
    episode = files.episode_ids(terminals)
    rng = np.random.default_rng(seed)
    a, b, k = [], [], []
    for off in offsets:
        if len(obs) <= off:
            continue
        i = rng.integers(0, len(obs) - off, 4 * per_offset)
        i = i[episode[i] == episode[i + off]][:per_offset]
        a.append(obs[i]), b.append(obs[i + off]), k.append(np.full(len(i), off, np.int32))
    if not a or not sum(len(x) for x in a):
        raise UserError(f'no episode is longer than {min(offsets)} steps; step pairs need longer episodes')
    return np.concatenate(a), np.concatenate(b), np.concatenate(k)


def moving(pairs, share=0.5, quantile=0.9, dims=2):
    """The pairs whose position moved at least `share` of the `quantile` displacement of their offset: over the
    first `dims` coordinates (a maze's xy), or with dims None over all of them, each scaled by its std.

    A pair k steps apart says "reachable in k steps", close to the shortest path only while the expert moves.
    Stitch episodes (OGBench: a goal 4 cells away, 201 steps) reach their goal in ~80 steps and hover there for
    the rest: on pointmaze-large-stitch 60% of the pairs 31 steps apart are under 0.5 apart, so all-pair medians
    put the critic's 0.6 steps at 31 real steps. Relative to each offset's own spread, so no unit is assumed.
    """
    a, b, k = pairs
    x, y = (np.asarray(v, np.float32)[:, slice(None) if dims is None else slice(0, dims)] for v in (a, b))
    scale = np.maximum(np.concatenate([x, y]).std(axis=0), 1e-6) if dims is None else 1.0
    moved = np.linalg.norm((x - y) / scale, axis=1)
    keep = np.zeros(len(k), bool)
    for off in np.unique(k):
        at = k == off
        keep |= at & (moved >= share * np.quantile(moved[at], quantile))
    return a[keep], b[keep], k[keep]


def fit(pm, critic_params, pairs_n):
    """pairs_n: (a, b, k) with a, b normalized -> knots (xp [J], fp [J]) float32, xp non-decreasing."""
    a, b, k = pairs_n
    steps = np.asarray(steps_to_goal(pm.critic_net.apply(critic_params, jnp.asarray(a), jnp.asarray(b)), pm.discount))
    offsets = np.unique(k)
    medians = np.maximum.accumulate([np.median(steps[k == off]) for off in offsets])
    return jnp.asarray(medians, jnp.float32), jnp.asarray(offsets, jnp.float32)


def apply(steps, knots):
    """Critic steps -> real steps through the fitted knots; knots None: unchanged."""
    if knots is None:
        return steps
    xp, fp = knots
    return jnp.where(steps > xp[-1], fp[-1] + (steps - xp[-1]), jnp.interp(steps, xp, fp))


def critic_steps(pm, critic_params, obs, goal, knots=None):
    """[B] the critic's (calibrated) steps from each obs to its goal (normalized)."""
    return apply(steps_to_goal(pm.critic_net.apply(critic_params, obs, goal), pm.discount), knots)
