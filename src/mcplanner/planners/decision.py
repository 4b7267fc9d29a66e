"""The two levels of the hierarchy in environment time, from one model (each level planned by the run's method's
plan verb: Alg. 2 for MCPlanner, a baseline's own sampler for a baseline; PLAN_VERBS).

The critic's value V(s, g) gives an estimate d of the steps to the goal. The coarse level plans to the goal at the
smallest trained stride k whose window spans d ((H - 1) k >= d), so the plan's duration matches the distance;
its keyframe about one dense window ahead becomes the subgoal. The dense level plans at planner.dense_stride (1;
DV's jumpy plans: 16) from the current state to that subgoal (or straight to the target when it is within one
dense window: then the coarse plan is not computed unless another row of the batch needs it); its actions are
executed.
With routing (routing.waypoints > 0), a goal beyond routing.reach steps is replaced, for this decision, by the
waypoint that planners/routing/target.py picks. With planner.coarse_run (MCPlanner-2) the coarse level is planned
by that run's model (Planner.coarse_level), the dense level by this run's.
"""

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from mcplanner.networks.critic import steps_to_goal
from mcplanner.planners import mcplanner
from mcplanner.planners.baselines import diffuser
from mcplanner.planners.mcplanner import Plan
from mcplanner.planners.routing import target as target_lib

# train.method -> its levels' plan: Alg. 2, or the sampled baselines' verb (their choices are settings).
PLAN_VERBS = {'mcplanner': mcplanner.plan, **{m: diffuser.plan for m in ('diffuser', 'dd', 'diffuserlite', 'dv')}}


class Decision(NamedTuple):
    dense: object  # Plan at stride 1, from the state to the subgoal: its actions are executed
    coarse: object  # Plan at `stride`, from the state to the goal or its waypoint
    stride: jax.Array  # [B] int32
    subgoal: jax.Array  # [B, obs] the dense level's target
    target: jax.Array  # [B, obs] the coarse level's target: the goal, or the waypoint routing picked
    route: jax.Array  # [B] estimated steps from the state to the goal (through the waypoint graph, with one)
    route_found: jax.Array  # [B] bool: False where the waypoint graph connects no path from the state to the goal
    coarse_used: jax.Array  # [B] bool: the subgoal came from the coarse plan (False: the target was within reach)


def choose_stride(distance, strides, horizon):
    """Smallest stride whose window spans `distance` steps, else the largest. distance [B] -> [B] int32."""
    strides = jnp.asarray(sorted(strides), jnp.int32)
    spans = (horizon - 1) * strides
    idx = jnp.sum(spans[None, :] < distance[:, None], axis=1)
    return strides[jnp.minimum(idx, len(strides) - 1)]


def estimated_distance(planner, obs, goal):
    """[B] the critic's steps from obs to goal; without a critic, one window of the coarsest stride."""
    pm = planner.model
    if pm.critic_net is None:
        return jnp.full(obs.shape[0], (pm.horizon - 1) * max(planner.strides), jnp.float32)
    return steps_to_goal(pm.critic_net.apply(planner.critic_params, obs, goal), pm.discount)


def reach_of(planner):
    """Steps beyond which the coarse level plans to a waypoint: routing.reach, or one coarse window."""
    return int(planner.routing_config.reach) or (planner.model.horizon - 1) * max(planner.strides)


def coarse_target(planner, obs, goal, to_goal):
    """(target [B, obs], its distance [B], the route to the goal [B], route found [B] bool) for the coarse level.
    Where the graph finds no path, the target is the reachable waypoint the critic puts nearest the goal."""
    r = planner.routing
    if r.waypoints is None or planner.model.critic_net is None:
        distance = estimated_distance(planner, obs, goal)
        return goal, distance, distance, jnp.ones(obs.shape[0], bool)
    rc = planner.routing_config
    choice = target_lib.choose(
        planner.model, planner.critic_params, obs, goal, r, reach_of(planner), float(rc.edge), to_goal, rc.hop_pool
    )
    return choice.target, choice.distance, choice.route, choice.route < target_lib.NO_ROUTE


def skipped_plan(planner, b, warm):
    """The coarse Plan of a decision whose batch does not use it: zeros, and the latent `warm` [B, H, D] carried
    over (zeros without one), so that the next decision that plans the coarse level starts from it."""
    pm, pc = planner.model, planner.config
    d, h, k = pm.obs_dim + pm.act_dim, pm.horizon, len(pc.coarse_times)
    z = jnp.zeros((b,), jnp.float32)
    return Plan(
        states=jnp.zeros((b, h, pm.obs_dim), jnp.float32),
        actions=jnp.zeros((b, h, pm.act_dim), jnp.float32),
        coarse_states=jnp.zeros((b, k, h, pm.obs_dim), jnp.float32),
        score=z,
        terminal_error=z,
        value=z,
        candidate_scores=jnp.zeros((b, pc.num_candidates), jnp.float32),
        eps=jnp.zeros((b, h, d), jnp.float32) if warm is None else warm,
    )


def coarse_plan(planner, obs, target, stride, rng, warm, needed):
    """The coarse level's Plan, computed only when some row of the batch needs it (`needed` [B] bool): with the
    routing layer the target is nearly always within one dense window, and the coarse plan would be discarded."""
    b = obs.shape[0]
    return jax.lax.cond(
        jnp.any(needed),
        # A decision reads only the chosen plan's states, so the hierarchy's intermediate queries (pictures of
        # one plan, mcplanner.synthesize) are not computed here.
        lambda: PLAN_VERBS[planner.model.method](planner, obs, target, stride, rng, warm=warm, with_hierarchy=False),
        lambda: skipped_plan(planner, b, warm),
    )


@functools.partial(jax.jit, static_argnames=('force_stride',))
def decide(planner, obs, goal, rng, *, to_goal=None, warm=None, force_stride=None):
    """obs, goal [B, obs] normalized -> Decision. `to_goal` [B, W]: the waypoints' graph distances to each goal
    (routing.to_goals, once per batch of goals). `warm`: the previous decision's (coarse eps, dense eps), each
    [B, H, D], as candidate 0 of each level. `force_stride` fixes the coarse stride instead of choosing it from
    the critic's distance."""
    pm, pc = planner.model, planner.config
    k_coarse, k_dense = jax.random.split(rng)
    dense_stride = pc.dense_stride
    dense_span = (pm.horizon - 1) * dense_stride
    target, distance, route, found = coarse_target(planner, obs, goal, to_goal)
    stride = choose_stride(distance, planner.strides, pm.horizon)
    if force_stride is not None:
        stride = jnp.full_like(stride, force_stride)
        distance = jnp.full_like(distance, (pm.horizon - 1) * force_stride)
    # The keyframe about one dense window ahead: index ceil((H - 1) / k), at most the last one.
    j = jnp.minimum(jnp.ceil(dense_span / stride).astype(jnp.int32), pm.horizon - 1)
    warm_coarse, warm_dense = (None, None) if warm is None else warm
    near = (stride <= dense_stride) | (distance <= dense_span)
    coarse_planner = planner if planner.coarse_level is None else planner.coarse_level
    coarse = coarse_plan(coarse_planner, obs, target, stride, k_coarse, warm_coarse, ~near)
    subgoal = jnp.where(near[:, None], target, coarse.states[jnp.arange(obs.shape[0]), j])
    # The keyframe where the executed part of the dense plan ends.
    progress_at = min(-(-pc.replan_every // dense_stride), pm.horizon - 1) if pc.dense_value == 'progress' else 0
    dense = PLAN_VERBS[pm.method](
        planner,
        obs,
        subgoal,
        jnp.full_like(stride, dense_stride),
        k_dense,
        warm=warm_dense,
        progress_at=progress_at,
        with_hierarchy=False,
    )
    return Decision(dense, coarse, stride, subgoal, target, route, found, ~near)
