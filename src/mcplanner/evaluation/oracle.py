"""The data's own motion on the evaluation episodes: the rule a maze dataset was collected with, run on the
protocol's episodes, with the dataset's action noise (how the data moves) or without it (the rule alone).
PointMaze's rule is OGBench's oracle (the unit vector toward the BFS subgoal cell); AntMaze's is the ant expert
steered by that unit vector (data/collect.py's rule, the expert's deterministic torques), so its rows say how
many of the protocol's goals the data's ant reaches within the time limit.

This is the yardstick for the model's actions: a model that imitates the data at best moves as the noisy
oracle does, while the routed straight line (controller 'line') also cuts corners through the line of sight."""

import time

import numpy as np
from tqdm import tqdm

from mcplanner.data.make import DEFAULT_EXPERT_DIRS
from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.data.registry import EXPERT_FAMILIES, get_spec
from mcplanner.env_reset import seeded_reset
from mcplanner.errors import UserError
from mcplanner.evaluation.expert import maze_action_fn
from mcplanner.evaluation.protocol import percent, protocol_episodes, seed_env_noise
from mcplanner.expert.train import load_expert


def oracle_action(geometry, xy, goal_xy, noise, rng):
    """The collection rule: unit vector toward the oracle subgoal, + N(0, noise^2) per dim, clipped to [-1, 1]."""
    direction = geometry.oracle_direction(xy, goal_xy)
    return np.clip(direction + rng.normal(0.0, noise, direction.shape), -1.0, 1.0).astype(np.float32)


def _rule(spec, geometry, noise, rng, steer):
    """actions(envs, active indices, observations) -> [n, act]: the collection rule for the active envs; `steer`
    (AntMaze): evaluation/expert.maze_action_fn, the expert's torques toward each env's oracle subgoal."""
    if spec.family == 'pointmaze':  # one env at a time: the rng's draws in the env order of the committed rows
        return lambda envs, idx, obs: np.stack(
            [oracle_action(geometry, e.get_xy(), e.cur_goal_xy, noise, rng) for e in (envs[i].unwrapped for i in idx)]
        )

    def ant(envs, idx, obs):
        goals = np.stack([envs[i].unwrapped.cur_goal_xy for i in idx])
        clean = np.asarray(steer(obs[idx], goals), np.float64)
        return np.clip(clean + rng.normal(0.0, noise, clean.shape), -1.0, 1.0).astype(np.float32)

    return ant


def evaluate_oracle(dataset, tasks, episodes_per_task, seed, noise, show_progress=True, expert_dir=None):
    """Per-task success (%) and mean episode of the collection rule with action noise `noise` on OGBench's
    protocol episodes of `dataset` (the same resets, in the same order, as evaluation/protocol.evaluate).
    AntMaze steers the ant expert under `expert_dir` (default runs/experts/ant), named in the result."""
    spec = get_spec(dataset)
    if spec.family not in ('pointmaze', 'antmaze'):
        raise UserError(f'the oracle rows replay how maze data is collected; {dataset} is no PointMaze or AntMaze')
    expert_record = None
    if spec.family == 'antmaze':
        expert_dir = expert_dir or DEFAULT_EXPERT_DIRS[EXPERT_FAMILIES[spec.family]]
        sac, actor, expert_record = load_expert(expert_dir)
    t0 = time.time()
    envs, resets, task_of = protocol_episodes(dataset, tasks, episodes_per_task, seed)
    seed_env_noise(seed)  # the protocol's start/goal noise
    obs = np.stack([seeded_reset(env, **kw)[0] for env, kw in zip(envs, resets, strict=True)])
    geometry = MazeGeometry.from_env(envs[0])
    steer = None if expert_record is None else maze_action_fn(sac, actor, geometry)
    rule = _rule(spec, geometry, noise, np.random.default_rng([seed, 1]), steer)
    active, success = np.ones(len(envs), bool), np.zeros(len(envs), bool)
    length = np.zeros(len(envs), np.int64)
    for _ in tqdm(range(spec.eval_max_steps), desc='oracle', unit='step', disable=not show_progress):
        idx = np.flatnonzero(active)
        for i, action in zip(idx, rule(envs, idx, obs), strict=True):
            obs[i], _, terminated, truncated, info = envs[i].step(action)
            length[i] += 1
            if terminated or truncated:
                active[i], success[i] = False, bool(info['success'])
        if not active.any():
            break
    for env in envs:
        env.close()
    per_task = {f'task{t}': percent(100.0 * success[task_of == t].mean()) for t in tasks}
    out = {
        'per_task_success': per_task,
        'overall_success': percent(np.mean(list(per_task.values()))),
        'mean_length': float(length.mean()),
        'noise': float(noise),
        'episodes': len(resets),
        'eval_minutes': (time.time() - t0) / 60,
    }
    if expert_record is not None:
        out['expert'] = {'dir': expert_dir, 'step': expert_record['step']}
    return out
