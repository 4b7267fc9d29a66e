"""OGBench's evaluation protocol: tasks 1-5, `episodes_per_task` episodes each, success as the env reports it,
the env's own time limit; all episodes of all tasks run as one batch of envs (split over a device mesh, with
finished episodes kept on disk for a resumed evaluation: evaluation/progress.py), or, where the envs are large,
as consecutive waves of at most MAX_ENVS[family] envs."""

import dataclasses
import functools
import gc
import os
import time

import gymnasium
import jax
import numpy as np

from mcplanner import configs
from mcplanner.data.registry import MAZE_FAMILIES, get_spec
from mcplanner.errors import UserError
from mcplanner.evaluation import progress
from mcplanner.planners.closed_loop import INVERSE_CONTROLLERS, EpisodeLog, run_episodes
from mcplanner.planners.planner import make_planner
from mcplanner.training.components import load_coarse_run

# Envs stepped together at most, per dataset family (absent: all of the protocol's episodes at once). A manipspace
# env holds about 170 MB (its MuJoCo model and dm_control's MJCF tree), so the protocol's 250 at once need 42 GB;
# in waves of 50, a cube-single evaluation peaked at about 11 GB.
MAX_ENVS = {'manipspace': 50}


def percent(x):
    """A success percentage as stored: 6 decimals, so that 28 of 50 is 56.0 and the mean of 90.8 and 65.6 is
    78.2, not 56.00000000000001 and 78.19999999999999."""
    return round(float(x), 6)


def make_eval_env(dataset, **make_kwargs):
    """OGBench's evaluation env of `dataset` (`make_kwargs`, e.g. render_mode, go to gymnasium.make)."""
    spec = get_spec(dataset)
    if spec.family in MAZE_FAMILIES:
        import ogbench.locomaze  # noqa: F401
    else:
        import ogbench.manipspace  # noqa: F401
    return gymnasium.make(spec.env_name, **make_kwargs)


def seed_env_noise(seed, wave=0):
    """Seed numpy's global RNG for a wave of the protocol's episodes: the maze env draws its start/goal noise from
    it, not from the reset seed."""
    np.random.seed(seed if wave == 0 else [seed, wave])


def run_planned_episodes(
    planner,
    trained,
    envs,
    resets,
    seed,
    max_steps,
    show_progress=True,
    controller='model',
    mesh=None,
    store=None,
    wave=0,
):
    """`planner` in closed loop on `envs` (reset with `resets`); closes the envs and returns the EpisodeLog.
    `store` (progress.EpisodeStore, or a wave's view of one): its episodes are not run again, and each episode
    that ends is added. `wave` > 0 draws the numpy and planner randomness of that wave (wave 0: the seed's own)."""
    seed_env_noise(seed, wave)
    key = jax.random.PRNGKey(seed)
    key = key if wave == 0 else jax.random.fold_in(key, wave)
    log = run_episodes(
        envs,
        resets,
        planner,
        trained.normalizer,
        key,
        max_steps,
        show_progress,
        controller,
        mesh=mesh,
        finished=None if store is None else dict(store.episodes),
        on_finish=None if store is None else store.add,
    )
    if store is not None:
        store.flush()
    for env in envs:
        env.close()
    return log


def protocol_resets(tasks, episodes_per_task, seed):
    """(reset kwargs, task) of every episode of OGBench's protocol, in the evaluation's order. The reset seed fixes
    an episode's start; a manipulation env's goal observation also holds two arm steps that its reset draws from
    an action space it creates unseeded, so the goal's arm dims (never its objects') vary a little between runs."""
    return [
        (dict(seed=seed * 100_000 + task * 1000 + ep, options=dict(task_id=int(task))), task)
        for task in tasks
        for ep in range(episodes_per_task)
    ]


def protocol_order(tasks, episodes_per_task, seed):
    """(reset kwargs [E], task of each [E] array) of OGBench's protocol, in the evaluation's order."""
    resets, task_of = zip(*protocol_resets(tasks, episodes_per_task, seed), strict=True)
    return list(resets), np.asarray(task_of)


def protocol_episodes(dataset, tasks, episodes_per_task, seed):
    """(envs, reset kwargs, task of each) of OGBench's protocol: every episode of every task, one env each."""
    resets, task_of = protocol_order(tasks, episodes_per_task, seed)
    return [make_eval_env(dataset) for _ in resets], resets, task_of


class _WaveStore:
    """A wave's view of an EpisodeStore: the wave's envs are numbered from 0, the store's from the protocol's
    first episode."""

    def __init__(self, store, offset, size):
        self.store, self.offset = store, offset
        self.episodes = {i - offset: ep for i, ep in store.episodes.items() if offset <= i < offset + size}

    def add(self, records):
        self.store.add({i + self.offset: ep for i, ep in records.items()})

    def flush(self):
        self.store.flush()


def merge_logs(logs):
    """One EpisodeLog of consecutive waves' logs, in the waves' order (coarse_used: the waves' fractions weighted
    by their episodes, since a log keeps no decision count)."""
    if len(logs) == 1:
        return logs[0]
    weights = np.asarray([len(g.success) for g in logs], np.float64)
    return EpisodeLog(
        success=np.concatenate([g.success for g in logs]),
        length=np.concatenate([g.length for g in logs]),
        paths=[p for g in logs for p in g.paths],
        actions=[a for g in logs for a in g.actions],
        goals=np.concatenate([g.goals for g in logs]),
        first_plan={k: np.concatenate([g.first_plan[k] for g in logs]) for k in logs[0].first_plan},
        planner_calls=sum(g.planner_calls for g in logs),
        plan_seconds=sum(g.plan_seconds for g in logs),
        coarse_used=float(np.average([g.coarse_used for g in logs], weights=weights)),
    )


def run_in_waves(run, dataset, resets, store, show_progress, controller):
    """`run(envs, resets, show_progress=, controller=, store=, wave=)` (run_planned_episodes with its planner bound)
    on the protocol's episodes, in waves of at most MAX_ENVS[family] envs, each wave's envs made and closed by it."""
    size = MAX_ENVS.get(get_spec(dataset).family, len(resets)) or len(resets)
    logs = []
    for wave, start in enumerate(range(0, len(resets), size)):
        part = resets[start : start + size]
        view = None if store is None else _WaveStore(store, start, len(part))
        envs = [make_eval_env(dataset) for _ in part]
        logs.append(run(envs, part, show_progress=show_progress, controller=controller, store=view, wave=wave))
        del envs  # closed by `run`; freed before the next wave's are made, so that two waves never coexist
        gc.collect()
    return merge_logs(logs)


def evaluate(
    trained,
    tasks,
    episodes_per_task,
    seed,
    config=None,
    show_progress=True,
    controller='model',
    mesh=None,
    progress_dir=None,
):
    """Per-task success rates (%) and the raw episode log of one evaluation seed, planned with `config` (a
    Config; default: the run's own); `controller` as planners/closed_loop.run_episodes takes it. `mesh`: the
    devices each decision's rows are split over. `progress_dir`: where finished episodes are kept until the
    caller has written the results (then `result['progress_file']` names the file to delete)."""
    if controller == 'line' and get_spec(trained.dataset).family != 'pointmaze':
        raise UserError(f"controller 'line' steers a point by its xy velocity; {trained.dataset} is no PointMaze")
    t0 = time.time()  # the minutes include building the routing layer
    config = config or trained.config
    if controller in INVERSE_CONTROLLERS and not configs.executes_inverse(config):
        raise UserError(
            f"controller {controller!r} drives the inverse model toward the router's target; plan with "
            '--set planner.execute=inverse'
        )
    planner = make_planner(trained, config, load_coarse_run(config))
    resets, task_of = protocol_order(tasks, episodes_per_task, seed)
    limit = get_spec(trained.dataset).eval_max_steps
    store = None
    if progress_dir is not None:
        name = progress.key_of(
            workdir=os.path.abspath(trained.workdir),
            step=trained.step,
            planner=dataclasses.asdict(config.planner),
            routing=dataclasses.asdict(config.routing),
            tasks=list(tasks),
            episodes=episodes_per_task,
            seed=seed,
            controller=controller,
        )
        store = progress.EpisodeStore(os.path.join(progress_dir, f'episodes_{name}.npz'))
    resumed = 0 if store is None else len(store.episodes)
    run = functools.partial(run_planned_episodes, planner, trained, seed=seed, max_steps=limit, mesh=mesh)
    log = run_in_waves(run, trained.dataset, resets, store, show_progress, controller)
    per_task = {f'task{t}': percent(100.0 * log.success[task_of == t].mean()) for t in tasks}
    result = {
        'per_task_success': per_task,
        'overall_success': percent(np.mean(list(per_task.values()))),
        'episodes': len(resets),
        'eval_minutes': (time.time() - t0) / 60,
        'planner_calls': log.planner_calls,
        'plan_seconds': log.plan_seconds,
        'coarse_used_fraction': log.coarse_used,  # of the decisions this call ran (none of a resumed run's kept)
        'mean_length': float(log.length.mean()),
        'episode_success': [bool(x) for x in log.success],
        'episode_length': [int(x) for x in log.length],
        'episodes_resumed': resumed,  # episodes kept from a killed evaluation of the same settings
    }
    if store is not None:
        result['progress_file'] = store.path
    return result, log, task_of
