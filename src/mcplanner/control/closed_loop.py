"""Run a batch of gymnasium envs in closed loop on the planner's actions, replanning on a fixed schedule.

All envs step together; every `replan_every` steps one batched planner call (all envs, all candidates) makes new
dense plans, whose actions are executed in order until the next call. Finished envs leave the planner's batch.

planner.action_gain scales the planned actions before the env's clip to its action box. A generative model
conditioned only on (start, goal) averages the data's actions over the paths it cannot tell apart, so its
actions come out shorter than the data's (|a| 0.79 against 0.96 on PointMaze windows, docs/RESULTS.md) and the
agent moves slower than the expert it learned from. A gain > 1 restores the data's speed; 1.3 raised success on
long routes (teleport, giant) and left large-navigate level (docs/RESULTS.md); default 1 until the other mazes
are measured. planner.gain_route_fraction > 0 applies it only while the planner's estimate of the route to the
goal is longer than that fraction of the steps left (executed_gain); measured no better than the gain always on.
"""

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from mcplanner.control import hazards, step_scale, waypoint_graph
from mcplanner.control import sight as sight_lib
from mcplanner.control.hierarchy import hierarchical_plan
from mcplanner.data.step_pairs import moving as moving_pairs


@dataclasses.dataclass
class EpisodeLog:
    success: np.ndarray  # [E] bool, info['success'] at each episode's last step
    length: np.ndarray  # [E] steps taken
    paths: list  # per env: [T, obs_dim] executed observations
    goals: np.ndarray  # [E, obs_dim] each episode's goal observation (info['goal'] at reset)
    first_plan: dict  # for plots: dense/coarse states and subgoal of the first planning call, per env (raw units)
    planner_calls: int
    plan_seconds: float


def smooth_actions(actions, width):
    """[B, H, A] -> [B, H, A]: each action the mean of the planned actions within width // 2 of it (the window
    shrinks at the plan's ends). width 1 returns the plan's actions."""
    if width <= 1:
        return actions
    h = actions.shape[1]
    half = width // 2
    csum = np.concatenate([np.zeros_like(actions[:, :1]), np.cumsum(actions, axis=1)], axis=1)
    lo = np.maximum(np.arange(h) - half, 0)
    hi = np.minimum(np.arange(h) + half + 1, h)
    return (csum[:, hi] - csum[:, lo]) / (hi - lo)[None, :, None]


def executed_gain(pc, route, steps_left):
    """[E] the gain each env's actions get until the next decision: planner.action_gain, or 1 where
    planner.gain_route_fraction > 0 and the estimated route [E] (steps) fits in that fraction of the steps left."""
    route = np.asarray(route, np.float32)
    if pc.gain_route_fraction <= 0:
        return np.full(route.shape, pc.action_gain, np.float32)
    return np.where(route > pc.gain_route_fraction * steps_left, pc.action_gain, 1.0).astype(np.float32)


def _padded_rows(active_rows, total):
    """The active envs' rows, padded (by repeating the first) to a size in total, ceil(total / 2), ... so that
    finished episodes stop costing planner compute while the jitted planner sees at most log2(total) shapes."""
    size = total
    while size > 1 and (size + 1) // 2 >= len(active_rows):
        size = (size + 1) // 2
    return np.concatenate([active_rows, np.full(size - len(active_rows), active_rows[0])])


@dataclasses.dataclass
class Routing:
    """What a decision uses besides the state and the goal, built once per batch of goals (prepare_routing):
    the normalized waypoints, their graph and its distances to each goal, the calibrated step knots, the data's
    gambles, the travel bound and the line of sight. A field is None where the planner does not use it."""

    waypoints: object = None  # [W, obs] normalized
    graph: object = None  # [W, W]
    to_goal: object = None  # [E, W], one row per goal
    knots: object = None
    discs: object = None
    bound: object = None
    sight: object = None
    seconds: float = 0.0  # building the graph: once per evaluation, not per decision

    def plan_kwargs(self, rows):
        """hierarchical_plan's routing arguments for the goals in `rows`."""
        return dict(
            waypoints=self.waypoints,
            to_goal=None if self.to_goal is None else self.to_goal[rows],
            graph=self.graph,
            knots=self.knots,
            discs=self.discs,
            bound=self.bound,
            sight=self.sight,
        )


def prepare_routing(trained, pm, pc, goals, waypoints=None, step_pairs=None, jumps=None, support=None):
    """goals [E, obs] raw units. `waypoints` [W, obs] raw units (control/waypoints.py), or None. `step_pairs`
    (a, b, k) raw units (data/step_pairs.py): with planner.calibrate_steps, the critic's steps are calibrated on
    them. `jumps` (centres, radii, step) of data/jumps.py: with planner.avoid_jumps, plans stay out of the data's
    gambles (control/hazards.py); with planner.travel_bound, no distance is shorter than its xy at `step` per
    step. `support` (occupied, origin, cell) of data/support.py: with planner.line_of_sight, waypoint targets and
    the graph's hops stay in sight through it (control/sight.py)."""
    norm = trained.normalizer
    goals = np.asarray(goals, np.float32)
    graph = to_goal = None  # the waypoint graph's paths [W, W] and to each goal [E, W], with planner.waypoint_edge
    sight = None
    if pc.line_of_sight and support is not None and waypoints is not None:
        sight = sight_lib.make(*support, norm)
    discs = max_step = bound = None
    if pc.avoid_jumps and jumps is not None and len(jumps[0]):
        centres, radii, _ = jumps
        discs = hazards.discs(centres, radii, pc.jump_margin, norm)
        if waypoints is not None:
            waypoints = waypoints[hazards.outside(waypoints, centres, radii, pc.jump_margin)]
    if pc.travel_bound and jumps is not None and jumps[2] > 0:
        max_step = float(jumps[2])
        bound = (jnp.asarray(norm.obs_std[:2]), max_step)
    waypoints_n = None if waypoints is None else norm.norm_obs(np.asarray(waypoints, np.float32))
    goal_n = norm.norm_obs(goals)
    knots = None
    if pc.calibrate_steps and waypoints_n is not None and pm.critic_net is not None:
        if step_pairs is None:
            raise ValueError('planner.calibrate_steps needs step_pairs (data/step_pairs.ensure)')
        a, b, k = moving_pairs(step_pairs)  # hovering pairs would inflate the unit (stitch)
        knots = step_scale.fit(pm, trained.critic_params, (norm.norm_obs(a), norm.norm_obs(b), k))
    if waypoints_n is not None and pc.waypoint_edge > 0 and pm.critic_net is not None:
        t0 = time.perf_counter()
        xy = None if max_step is None else waypoints  # bound the graph's hops by travel (planner.travel_bound)
        graph = waypoint_graph.graph_distances(
            pm, trained.critic_params, waypoints_n, pc.waypoint_edge, knots, xy=xy, max_step=max_step, sight=sight
        )
        to_goal = waypoint_graph.distance_to_goals(
            pm,
            trained.critic_params,
            waypoints_n,
            graph,
            goal_n,
            pc.waypoint_edge,
            knots=knots,
            xy=xy,
            goal_xy=goals,
            max_step=max_step,
            sight=sight,
        )
        graph_seconds = time.perf_counter() - t0
    else:
        graph_seconds = 0.0
    return Routing(waypoints_n, graph, to_goal, knots, discs, bound, sight, graph_seconds)


def run_episodes(
    envs,
    reset_kwargs,
    trained,
    pm,
    pc,
    strides,
    rng,
    max_steps,
    show_progress=True,
    waypoints=None,
    step_pairs=None,
    jumps=None,
    support=None,
):
    """Runs the envs to the end of their episodes; the routing arguments are prepare_routing's."""
    norm = trained.normalizer
    obs, goals = [], []
    for env, kw in zip(envs, reset_kwargs, strict=True):
        ob, info = env.reset(**kw)
        obs.append(ob)
        goals.append(info['goal'])
    obs, goals = np.asarray(obs, np.float32), np.asarray(goals, np.float32)
    routing = prepare_routing(trained, pm, pc, goals, waypoints, step_pairs, jumps, support)
    e = len(envs)
    active = np.ones(e, bool)
    success = np.zeros(e, bool)
    length = np.zeros(e, np.int64)
    paths = [[o.copy()] for o in obs]
    goal_n = norm.norm_obs(goals)
    actions = None
    gain = np.full(e, pc.action_gain, np.float32)  # per env, set at each decision (executed_gain)
    warm = None  # per env: the last decision's (coarse eps, dense eps), with planner.warm_start
    first_plan = None
    calls, plan_seconds = 0, routing.seconds
    sigma = float(trained.config.model.prior_sigma)
    bar = tqdm(total=max_steps, desc='episodes', unit='step', disable=not show_progress, dynamic_ncols=True)
    for t in range(max_steps):
        if not active.any():
            break
        k = t % pc.replan_every
        if k == 0:
            rng, key = jax.random.split(rng)
            t0 = time.perf_counter()
            live = np.flatnonzero(active)
            rows = _padded_rows(live, e)
            dense, coarse, stride, subgoal, route = hierarchical_plan(
                pm,
                trained.params,
                trained.critic_params,
                norm.norm_obs(obs[rows]),
                goal_n[rows],
                key,
                pc=pc,
                sigma=sigma,
                strides=tuple(strides),
                warm=None if warm is None else (warm[0][rows], warm[1][rows]),
                **routing.plan_kwargs(rows),
            )
            if pc.warm_start:
                if warm is None:
                    shape = (e,) + dense.eps.shape[1:]
                    warm = (np.zeros(shape, np.float32), np.zeros(shape, np.float32))
                warm[0][live] = np.asarray(coarse.eps)[: len(live)]
                warm[1][live] = np.asarray(dense.eps)[: len(live)]
            actions = np.zeros((e,) + dense.actions.shape[1:], np.float32)
            planned = np.asarray(norm.denorm_act(np.asarray(dense.actions)))[: len(live)]
            actions[live] = smooth_actions(planned, pc.action_smooth)
            gain[live] = executed_gain(pc, np.asarray(route)[: len(live)], max_steps - t)
            plan_seconds += time.perf_counter() - t0
            calls += 1
            if first_plan is None:
                first_plan = {
                    'dense': norm.denorm_obs(np.asarray(dense.states)),
                    'dense_actions': actions.copy(),
                    'coarse': norm.denorm_obs(np.asarray(coarse.states)),
                    'subgoal': norm.denorm_obs(np.asarray(subgoal)),
                    'stride': np.asarray(stride),
                }
        for i in np.flatnonzero(active):
            a = np.clip(gain[i] * actions[i, k], -1.0, 1.0)
            ob, _, terminated, truncated, info = envs[i].step(a)
            obs[i] = ob
            paths[i].append(ob.copy())
            length[i] += 1
            if terminated or truncated:
                active[i] = False
                success[i] = bool(info['success'])
        bar.update(1)
        bar.set_postfix(active=int(active.sum()), success=int(success.sum()))
    bar.close()
    return EpisodeLog(success, length, [np.asarray(p) for p in paths], goals, first_plan, calls, plan_seconds)
