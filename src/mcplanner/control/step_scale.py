"""The critic's steps in real environment steps, for the waypoint graph's edges and reach.

The expectile critic is optimistic, most at short range: on PointMaze medium it puts states 2 / 4 / 8 steps
apart in one episode at 0.37 / 1.22 / 3.88 steps (docs/RESULTS.md). The waypoint graph sums such short hops, so its
path lengths come out a third to a quarter of real ones and shortest paths prefer chains of tiny hops. A
monotone map fitted on the run's step pairs (data/step_pairs.py) fixes the unit: knot j is (the critic's median
steps over pairs k_j apart, k_j); between knots it interpolates, beyond the last it adds steps one to one, below
the first it gives k_1. Then `waypoint_edge` and `waypoint_reach` are in real steps.
"""

import jax.numpy as jnp
import numpy as np

from mcplanner.training.critic_update import steps_to_goal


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
