"""OGBench's evaluation protocol: tasks 1-5, `episodes_per_task` episodes each, success as the env reports it,
the env's own time limit; all episodes of all tasks run as one batch of envs."""

import time

import gymnasium
import jax
import numpy as np

from mcplanner import configs
from mcplanner.control.closed_loop import run_episodes
from mcplanner.data import jumps, step_pairs, support, waypoints
from mcplanner.data.registry import get_spec
from mcplanner.planners.mcplanner import planner_model


def percent(x):
    """A success percentage as stored: 6 decimals, so that 28 of 50 is 56.0 and the mean of 90.8 and 65.6 is
    78.2, not 56.00000000000001 and 78.19999999999999."""
    return round(float(x), 6)


def make_eval_env(dataset):
    spec = get_spec(dataset)
    if spec.family in ('pointmaze', 'antmaze'):
        import ogbench.locomaze  # noqa: F401
    else:
        import ogbench.manipspace  # noqa: F401
    return gymnasium.make(spec.env_name)


def routing_data(trained, pc):
    """The run's per-dataset files that the planner `pc` uses (waypoints, step pairs, jumps, occupancy grid),
    made and saved beside the run on first use (from the training file it was trained on); keyword arguments of
    control/closed_loop.prepare_routing."""
    where = trained.dataset_dir
    points = (
        waypoints.ensure(trained.workdir, trained.dataset, pc.waypoints, where, method=pc.waypoint_draw)
        if pc.waypoints > 0
        else None
    )
    return dict(
        waypoints=points,
        step_pairs=step_pairs.ensure(trained.workdir, trained.dataset, where)
        if points is not None and pc.calibrate_steps
        else None,
        jumps=jumps.ensure(trained.workdir, trained.dataset, where) if pc.avoid_jumps or pc.travel_bound else None,
        support=support.ensure(trained.workdir, trained.dataset, where)
        if points is not None and pc.line_of_sight
        else None,
    )


def run_planned_episodes(trained, envs, resets, pc, seed, max_steps, show_progress=True):
    """The planner `pc` in closed loop on `envs` (reset with `resets`), with the run's routing data
    (routing_data); closes the envs and returns the EpisodeLog."""
    np.random.seed(seed)  # the maze env draws its start/goal noise from numpy's global RNG
    log = run_episodes(
        envs,
        resets,
        trained,
        planner_model(trained),
        pc,
        tuple(trained.strides),
        jax.random.PRNGKey(seed),
        max_steps,
        show_progress,
        **routing_data(trained, pc),
    )
    for env in envs:
        env.close()
    return log


def evaluate(trained, tasks, episodes_per_task, seed, planner_config=None, show_progress=True):
    """Returns per-task success rates (%) and the raw episode log of one evaluation seed."""
    pc = planner_config or configs.planner_of(trained.config)
    spec = get_spec(trained.dataset)
    envs, resets, task_of = [], [], []
    for task in tasks:
        for ep in range(episodes_per_task):
            envs.append(make_eval_env(trained.dataset))
            resets.append(dict(seed=seed * 100_000 + task * 1000 + ep, options=dict(task_id=int(task))))
            task_of.append(task)
    t0 = time.time()
    log = run_planned_episodes(trained, envs, resets, pc, seed, spec.eval_max_steps, show_progress)
    task_of = np.asarray(task_of)
    per_task = {f'task{t}': percent(100.0 * log.success[task_of == t].mean()) for t in tasks}
    return (
        {
            'per_task_success': per_task,
            'overall_success': percent(np.mean(list(per_task.values()))),
            'episodes': len(envs),
            'eval_minutes': (time.time() - t0) / 60,
            'planner_calls': log.planner_calls,
            'plan_seconds': log.plan_seconds,
            'mean_length': float(log.length.mean()),
        },
        log,
        task_of,
    )
