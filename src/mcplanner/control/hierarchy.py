"""The two levels of the hierarchy in environment time, from one model.

The critic's value V(s, g) gives an estimate d of the steps to the goal. The coarse level plans to the goal at the
smallest trained stride k whose window spans d ((H - 1) k >= d), so the plan's duration matches the distance;
its keyframe about one dense window ahead becomes the subgoal. The dense level plans at stride 1 from the current
state to that subgoal (or straight to the goal when it is within one dense window); its actions are executed.
Goals beyond one coarse window go through a waypoint first (control/waypoints.py), when the planner has them.
"""

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from mcplanner.control import waypoints as waypoint_lib
from mcplanner.planners.mcplanner import plan
from mcplanner.training.critic_update import steps_to_goal


class Decision(NamedTuple):
    dense: object  # Plan at stride 1, from the state to the subgoal: its actions are executed
    coarse: object  # Plan at `stride`, from the state to the goal or its waypoint
    stride: jax.Array  # [B] int32
    subgoal: jax.Array  # [B, obs]
    route: jax.Array  # [B] estimated steps from the state to the goal (through the waypoint graph, with one)


def choose_stride(distance, strides, horizon):
    """Smallest stride whose window spans `distance` steps, else the largest. distance [B] -> [B] int32."""
    strides = jnp.asarray(sorted(strides), jnp.int32)
    spans = (horizon - 1) * strides
    idx = jnp.sum(spans[None, :] < distance[:, None], axis=1)
    return strides[jnp.minimum(idx, len(strides) - 1)]


def estimated_distance(pm, critic_params, obs, goal, fallback_stride):
    if pm.critic_net is None:  # no critic: assume the coarsest level
        return jnp.full(obs.shape[0], (pm.horizon - 1) * fallback_stride, jnp.float32)
    return steps_to_goal(pm.critic_net.apply(critic_params, obs, goal), pm.discount)


def reach_of(pc, strides, horizon):
    """Steps beyond which the coarse level plans to a waypoint: planner.waypoint_reach, or one coarse window."""
    return int(pc.waypoint_reach) or (horizon - 1) * max(strides)


@functools.partial(jax.jit, static_argnames=('pm', 'pc', 'sigma', 'strides', 'force_stride'))
def hierarchical_plan(
    pm,
    params,
    critic_params,
    obs,
    goal,
    rng,
    *,
    pc,
    sigma,
    strides,
    force_stride=None,
    warm=None,
    waypoints=None,
    to_goal=None,
    graph=None,
    knots=None,
    discs=None,
    bound=None,
    sight=None,
):
    """obs, goal [B, obs] normalized -> Decision (dense Plan, coarse Plan, coarse stride, subgoal, route).
    `force_stride` fixes the coarse stride instead of choosing it from the critic's distance. `warm`: the
    previous decision's (coarse eps, dense eps), each [B, H, D], as candidate 0 of each level. `waypoints`
    [W, obs] (normalized): a goal beyond reach_of(...) steps is replaced, for the coarse level, by the waypoint
    the critic picks (control/waypoints.py); `to_goal` [B, W] and `graph` [W, W]: the waypoints' graph
    distances to each goal and to each other (control/waypoint_graph.py, with planner.waypoint_edge > 0);
    `knots`: the critic's steps calibrated to real ones (control/step_scale.py, with planner.calibrate_steps).
    `discs`: the data's gambles, which plans at both levels stay out of (control/hazards.py, planner.avoid_jumps).
    `bound` (xy std, max_step): the waypoint choice's travel bound (planner.travel_bound). `sight`
    (control/sight.py): the waypoint choice's line of sight (planner.line_of_sight)."""
    k_coarse, k_dense = jax.random.split(rng)
    dense_span = pm.horizon - 1
    if waypoints is not None and pm.critic_net is not None:
        goal, distance, route = waypoint_lib.choose(
            pm,
            critic_params,
            obs,
            goal,
            waypoints,
            reach_of(pc, strides, pm.horizon),
            to_goal=to_goal,
            graph=graph,
            edge=float(pc.waypoint_edge),
            knots=knots,
            bound=bound,
            sight=sight,
        )
    else:
        distance = estimated_distance(pm, critic_params, obs, goal, max(strides))
        route = distance
    stride = choose_stride(distance, strides, pm.horizon)
    if force_stride is not None:
        stride = jnp.full_like(stride, force_stride)
        distance = jnp.full_like(distance, (pm.horizon - 1) * force_stride)
    # The keyframe about one dense window ahead: index ceil((H - 1) / k), at most the last one.
    j = jnp.minimum(jnp.ceil(dense_span / stride).astype(jnp.int32), pm.horizon - 1)
    value_at = j if pc.coarse_value == 'subgoal' else None
    warm_coarse, warm_dense = (None, None) if warm is None else warm
    coarse = plan(
        pm,
        params,
        critic_params,
        obs,
        goal,
        stride,
        k_coarse,
        pc=pc,
        sigma=sigma,
        value_at=value_at,
        warm=warm_coarse,
        discs=discs,
    )
    subgoal = coarse.states[jnp.arange(obs.shape[0]), j]
    near = (stride <= 1) | (distance <= dense_span)
    subgoal = jnp.where(near[:, None], goal, subgoal)
    dense = plan(
        pm,
        params,
        critic_params,
        obs,
        subgoal,
        jnp.ones_like(stride),
        k_dense,
        pc=pc,
        sigma=sigma,
        with_hierarchy=False,
        warm=warm_dense,
        progress_at=min(pc.replan_every, pm.horizon - 1) if pc.dense_value == 'progress' else 0,
        discs=discs,
    )
    return Decision(dense, coarse, stride, subgoal, route)
