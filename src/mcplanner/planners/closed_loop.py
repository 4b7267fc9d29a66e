"""Run a batch of gymnasium envs in closed loop on the planner's actions, replanning on a fixed schedule.

All envs step together; every `replan_every` steps one batched decision (all envs, all candidates) makes new
dense plans, whose actions are executed in order until the next decision. Finished envs leave the planner's batch.
Episodes already run (a resumed evaluation passes them as `finished`) are reset with the others, so that every env
draws the start and goal noise it draws in an uninterrupted run, and are then left out.

planner.action_gain scales the planned actions before the env's clip to its action box. A generative model
conditioned only on (start, goal) averages the data's actions over the paths it cannot tell apart, so its
actions come out shorter than the data's (|a| 0.79 against 0.96 on PointMaze windows, docs/DESIGN.md) and the
agent moves slower than the expert it learned from. A gain > 1 restores the data's speed; 1.3 raises success on
long routes (teleport, giant) and leaves large-navigate level (docs/RESULTS.md); the default stays 1 until every
maze is measured with it.

planner.action_window w > 1 executes, at step k after a decision, the mean of the plan's actions k .. k + w - 1
instead of action k alone: a moving average along the plan, which keeps the direction the plan's actions
travel on average and cancels the zig-zag that the model copies from the data's noisy expert, so that a gain
then speeds the agent along the route instead of into the clip. The actions are still the model's; the row that
executes them unfiltered is reported beside it (docs/RESULTS.md).

A state-only baseline (DD, DiffuserLite, DV) executes, at every step, its inverse-dynamics model's action from the
observed state toward the dense plan's next keyframe (step_targets): a_t = f(s_t, s_plan, gap), as those methods
do, with the plan itself made every `replan_every` steps like every method's. Any other run does the same with
planner.execute 'inverse' (configs.executes_inverse): its planned states are followed and its actions unused.
planner.track_ahead L > 1 aims at the plan's state L steps ahead instead, with the gap the inverse model was
trained for (at most inverse.max_gap): an inverse model of one-step gaps then drives the agent as fast as the
action box allows toward a point further along the plan, which cuts the corners of a plan that zig-zags as the
data's noisy expert does (docs/DESIGN.md).

controller='line' (PointMaze only, where the action is a velocity) is the control row that measures the model's
share of the routed planner: the decisions are the same, but each step executes the unit vector from the agent's
xy toward the dense level's target (Decision.subgoal) instead of the model's action, so the GCTM's output is never
executed.

controller='target' is the same control row where the action is a torque (AntMaze), for a run executed through
its inverse model: each step executes f(s_t, the dense level's target, track_ahead) instead of f(s_t, the plan's
state track_ahead steps on, ...), so the GCTM's plan is never followed.

controller='router' drives the inverse model toward the routing layer's target (Decision.target: the goal, or the
waypoint the router picked) instead, even where the coarse plan made the dense level's subgoal: the model-out row
for a routing whose reach spans more than one dense window, where the coarse level carries the route (with the
committed reach the two targets coincide in nearly every decision).
"""

import dataclasses
import functools
import time

import jax
import numpy as np
from tqdm import tqdm

from mcplanner import sharding
from mcplanner.env_reset import seeded_reset
from mcplanner.planners import routing as routing_lib
from mcplanner.planners.decision import decide

FIRST_PLAN = ('dense', 'dense_actions', 'coarse', 'subgoal', 'stride', 'coarse_used')
# the model's planned actions; a straight line toward the dense level's target (PointMaze); the inverse model
# toward it; the inverse model toward the routing layer's target (Decision.target)
CONTROLLERS = ('model', 'line', 'target', 'router')
INVERSE_CONTROLLERS = ('target', 'router')  # controllers that drive the run's inverse model


@dataclasses.dataclass
class EpisodeLog:
    success: np.ndarray  # [E] bool, info['success'] at each episode's last step
    length: np.ndarray  # [E] steps taken
    paths: list  # per env: [T, obs_dim] executed observations
    actions: list  # per env: [T - 1, act_dim] the actions executed between them (replayable: evaluation/frames.py)
    goals: np.ndarray  # [E, obs_dim] each episode's goal observation (info['goal'] at reset)
    first_plan: dict  # for plots: each env's first decision (FIRST_PLAN keys, raw units), [E, ...] arrays
    planner_calls: int
    plan_seconds: float
    coarse_used: float  # the fraction of env decisions whose subgoal came from a coarse plan (Decision.coarse_used)


def _padded_rows(active_rows, total, multiple=1):
    """The active envs' rows, padded (by repeating the first) to a size in total, ceil(total / 2), ... so that
    finished episodes stop costing planner compute while the jitted planner sees at most log2(total) shapes;
    each size rounded up to a multiple of `multiple` (the devices the rows are split over)."""
    size = total
    while size > 1 and (size + 1) // 2 >= len(active_rows):
        size = (size + 1) // 2
    size = -(-size // multiple) * multiple
    return np.concatenate([active_rows, np.full(size - len(active_rows), active_rows[0])])


class _Batch:
    """The envs' state between steps: observations, goals, what is still running, and the plans being executed."""

    def __init__(self, envs, reset_kwargs, normalizer):
        obs, goals = [], []
        for env, kw in zip(envs, reset_kwargs, strict=True):
            ob, info = seeded_reset(env, **kw)
            obs.append(ob)
            goals.append(info['goal'])
        self.envs, self.norm = envs, normalizer
        self.obs, self.goals = np.asarray(obs, np.float32), np.asarray(goals, np.float32)
        self.goal_n = normalizer.norm_obs(self.goals)
        e = len(envs)
        self.active, self.success = np.ones(e, bool), np.zeros(e, bool)
        self.length = np.zeros(e, np.int64)
        self.paths = [[o.copy()] for o in self.obs]
        self.executed = [[] for _ in envs]
        self.actions, self.warm, self.first_plan = None, None, None
        self.plan_states = None  # [E, H, obs] normalized: the dense plans, for inverse-dynamics actions
        self.step_actions = None  # [E, act] raw: this step's inverse-dynamics actions (state-only methods)
        self.targets = np.zeros_like(self.obs)  # [E, obs] raw: the dense level's target of the last decision
        self.targets_n = np.zeros_like(self.obs)  # [E, obs] normalized: the same, as the inverse model reads it
        self.route_targets_n = np.zeros_like(self.obs)  # [E, obs] normalized: Decision.target
        self.planned = np.zeros(e, bool)  # the env's first decision is in first_plan
        self.decisions, self.coarse_decisions = 0, 0  # env decisions, and those that used the coarse plan
        self.restored = {}

    def restore(self, finished):
        """Marks the episodes of `finished` ({env index: episode(i) of an earlier run}) as done, with their records."""
        for i, ep in finished.items():
            self.active[i], self.success[i], self.length[i] = False, ep['success'], ep['length']
            self.paths[i] = list(ep['path'])
            self.executed[i] = list(ep.get('executed', []))  # absent from files of earlier versions
        self.restored = finished

    def episode(self, i):
        """The record of finished env i: success, length, executed path and its first decision."""
        first = {k: self.first_plan[k][i] for k in FIRST_PLAN}
        return {
            'success': bool(self.success[i]),
            'length': int(self.length[i]),
            'path': np.asarray(self.paths[i]),
            'executed': self.executed_actions(i),
            **{f'first_{k}': v for k, v in first.items()},
        }

    def executed_actions(self, i):
        """[T, act] the actions env i executed ([0, 0] before its first step)."""
        return np.asarray(self.executed[i], np.float32) if self.executed[i] else np.zeros((0, 0), np.float32)

    def keep_first_plan(self, live, plan):
        """plan: FIRST_PLAN key -> rows of the live envs; kept for the envs not planned before."""
        if self.first_plan is None:
            e = len(self.envs)
            rows = plan or {k: np.asarray(ep[f'first_{k}'])[None] for ep in self.restored.values() for k in FIRST_PLAN}
            self.first_plan = {k: np.zeros((e,) + v.shape[1:], v.dtype) for k, v in rows.items()}
            for i, ep in self.restored.items():
                for k in FIRST_PLAN:
                    self.first_plan[k][i] = ep[f'first_{k}']
        if not plan:
            return
        new = ~self.planned[live]
        for k, v in plan.items():
            self.first_plan[k][live[new]] = v[new]
        self.planned[live] = True

    def action(self, i, k, gain, window, controller):
        if controller == 'line':
            direction = self.targets[i, :2] - self.obs[i, :2]
            return (direction / max(float(np.linalg.norm(direction)), 1e-6)).astype(np.float32)
        planned = self.actions[i, k : k + window].mean(0) if self.step_actions is None else self.step_actions[i]
        return np.clip(gain * planned, -1.0, 1.0)

    def step(self, k, gain, window, controller):
        """Every running env executes action k of its plan (with `window` > 1 the mean of its actions k .. k +
        window - 1, as far as the plan goes; times `gain`, clipped to the action box), or with controller 'line'
        the unit vector toward its target."""
        for i in np.flatnonzero(self.active):
            action = self.action(i, k, gain, window, controller)
            ob, _, terminated, truncated, info = self.envs[i].step(action)
            self.executed[i].append(action)
            self.obs[i] = ob
            self.paths[i].append(ob.copy())
            self.length[i] += 1
            if terminated or truncated:
                self.active[i] = False
                self.success[i] = bool(info['success'])


def _decide(planner, batch, to_goal, key, mesh):
    """One decision for the running envs (their rows split over `mesh`); stores their dense actions (raw units)
    and warm-start latents."""
    live = np.flatnonzero(batch.active)
    rows = _padded_rows(live, len(batch.envs), mesh.size)
    warm = None if batch.warm is None else (batch.warm[0][rows], batch.warm[1][rows])
    obs, goal, to_goal = batch.norm.norm_obs(batch.obs[rows]), batch.goal_n[rows], _rows(to_goal, rows)
    obs, goal, to_goal, warm = sharding.split((obs, goal, to_goal, warm), mesh)
    d = decide(planner, obs, goal, key, to_goal=to_goal, warm=warm)
    if planner.config.warm_start:
        if batch.warm is None:
            shape = (len(batch.envs),) + d.dense.eps.shape[1:]
            batch.warm = (np.zeros(shape, np.float32), np.zeros(shape, np.float32))
        batch.warm[0][live] = np.asarray(d.coarse.eps)[: len(live)]
        batch.warm[1][live] = np.asarray(d.dense.eps)[: len(live)]
    batch.actions = np.zeros((len(batch.envs),) + d.dense.actions.shape[1:], np.float32)
    batch.actions[live] = np.asarray(batch.norm.denorm_act(np.asarray(d.dense.actions)))[: len(live)]
    batch.targets_n[live] = np.asarray(d.subgoal)[: len(live)]
    batch.targets[live] = batch.norm.denorm_obs(batch.targets_n[live])
    batch.route_targets_n[live] = np.asarray(d.target)[: len(live)]  # read only normalized, by the inverse model
    if planner.model.inverse_net is not None:
        if batch.plan_states is None:
            batch.plan_states = np.zeros((len(batch.envs),) + d.dense.states.shape[1:], np.float32)
        batch.plan_states[live] = np.asarray(d.dense.states)[: len(live)]
    batch.decisions += len(live)
    batch.coarse_decisions += int(np.asarray(d.coarse_used)[: len(live)].sum())
    if not batch.planned[live].all():
        n = len(live)
        plan = {
            'dense': batch.norm.denorm_obs(np.asarray(d.dense.states)[:n]),
            'dense_actions': batch.actions[live],
            'coarse': batch.norm.denorm_obs(np.asarray(d.coarse.states)[:n]),
            'subgoal': batch.targets[live],
            'stride': np.asarray(d.stride)[:n],
            'coarse_used': np.asarray(d.coarse_used)[:n],
        }
        batch.keep_first_plan(live, plan)


def step_targets(k, dense_stride, horizon, ahead=1):
    """(keyframe index, gap in steps) of the dense plan's keyframe at least `ahead` steps past step `k` after the
    decision (ahead 1: the next keyframe): the plan's keyframe j lies j * dense_stride steps after it. Past the
    plan's end, its last keyframe, one step away."""
    index = min((k + ahead - 1) // dense_stride + 1, horizon - 1)
    return index, max(index * dense_stride - k, 1)


@functools.cache
def _inverse_fn(net):
    return jax.jit(net.apply)


def _inverse_step_actions(planner, batch, k, controller='model'):
    """[E, act] raw: f(s_t, the plan's keyframe planner.track_ahead steps on, its gap) for every env (finished
    ones are not executed); with controller 'target', f(s_t, the dense level's target, track_ahead); 'router',
    f(s_t, the routing layer's target, track_ahead)."""
    pm = planner.model
    if controller in INVERSE_CONTROLLERS:
        target = batch.targets_n if controller == 'target' else batch.route_targets_n
        gap = planner.config.track_ahead
    else:
        index, gap = step_targets(k, planner.config.dense_stride, pm.horizon, planner.config.track_ahead)
        target = batch.plan_states[:, index]
    e = len(batch.envs)
    a = _inverse_fn(pm.inverse_net)(
        planner.inverse_params,
        batch.norm.norm_obs(batch.obs),
        target,
        np.full(e, min(gap, pm.inverse_net.max_gap), np.int32),
    )
    return batch.norm.denorm_act(np.asarray(a))


def _rows(x, rows):
    return None if x is None else x[rows]


def run_episodes(
    envs,
    reset_kwargs,
    planner,
    normalizer,
    rng,
    max_steps,
    show_progress=True,
    controller='model',
    mesh=None,
    finished=None,
    on_finish=None,
):
    """Resets the envs with `reset_kwargs` and runs them to the end of their episodes with `planner`
    (planners/planner.Planner) -> EpisodeLog. `controller`: one of CONTROLLERS (see the module's docstring).
    `mesh` (mcplanner/sharding.py): each decision's rows are split over its devices (default: one device).
    `finished`: {env index: record} of episodes already run, left out; `on_finish(records)` gets
    {env index: record} of the episodes that ended at each step (records as _Batch.episode makes them)."""
    if controller not in CONTROLLERS:
        raise ValueError(f'controller must be one of {CONTROLLERS}, got {controller!r}')
    if controller in INVERSE_CONTROLLERS and planner.model.inverse_net is None:
        raise ValueError(f"controller {controller!r} drives the inverse model: plan with planner.execute 'inverse'")
    mesh = mesh or sharding.make_mesh(1)
    planner = sharding.replicate(planner, mesh)
    batch = _Batch(envs, reset_kwargs, normalizer)
    batch.restore(finished or {})
    t0 = time.perf_counter()
    to_goal = routing_lib.to_goals(planner, batch.goal_n)  # fixed per episode: once per batch of goals
    to_goal = None if to_goal is None else np.asarray(to_goal)
    plan_seconds, calls = time.perf_counter() - t0, 0
    gain = np.float32(planner.config.action_gain)
    bar = tqdm(total=max_steps, desc='episodes', unit='step', disable=not show_progress, dynamic_ncols=True)
    for t in range(max_steps):
        if not batch.active.any():
            break
        k = t % planner.config.replan_every
        if k == 0:
            rng, key = jax.random.split(rng)
            t0 = time.perf_counter()
            _decide(planner, batch, to_goal, key, mesh)
            plan_seconds += time.perf_counter() - t0
            calls += 1
        if planner.model.inverse_net is not None:  # counted as planning time: it is the method's controller
            t0 = time.perf_counter()
            batch.step_actions = _inverse_step_actions(planner, batch, k, controller)
            plan_seconds += time.perf_counter() - t0
        running = batch.active.copy()
        batch.step(k, gain, planner.config.action_window, controller)
        ended = np.flatnonzero(running & ~batch.active)
        if on_finish is not None and len(ended):
            on_finish({int(i): batch.episode(i) for i in ended})
        bar.update(1)
        bar.set_postfix(active=int(batch.active.sum()), success=int(batch.success.sum()))
    bar.close()
    paths = [np.asarray(p) for p in batch.paths]
    actions = [batch.executed_actions(i) for i in range(len(envs))]
    if batch.first_plan is None:  # every episode was restored
        batch.keep_first_plan(np.zeros(0, np.int64), {})
    coarse_used = batch.coarse_decisions / max(batch.decisions, 1)
    return EpisodeLog(
        batch.success, batch.length, paths, actions, batch.goals, batch.first_plan, calls, plan_seconds, coarse_used
    )
