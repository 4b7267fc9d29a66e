"""The data's own motion on the evaluation episodes: OGBench's PointMaze oracle (the unit vector toward the BFS
subgoal cell, the rule the datasets were collected with) run on the protocol's episodes, with the dataset's
action noise (how the data moves) or without it (the rule alone).

This is the yardstick for the model's actions: a model that imitates the data at best moves as the noisy
oracle does, while the routed straight line (controller 'line') also cuts corners through the line of sight."""

import time

import numpy as np
from tqdm import tqdm

from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.data.registry import get_spec
from mcplanner.errors import UserError
from mcplanner.evaluation.protocol import percent, protocol_episodes, seed_env_noise


def oracle_action(geometry, xy, goal_xy, noise, rng):
    """The collection rule: unit vector toward the oracle subgoal, + N(0, noise^2) per dim, clipped to [-1, 1]."""
    direction = geometry.oracle_direction(xy, goal_xy)
    return np.clip(direction + rng.normal(0.0, noise, direction.shape), -1.0, 1.0).astype(np.float32)


def evaluate_oracle(dataset, tasks, episodes_per_task, seed, noise, show_progress=True):
    """Per-task success (%) and mean episode of the oracle with action noise `noise` on OGBench's protocol
    episodes of `dataset` (the same resets, in the same order, as evaluation/protocol.evaluate)."""
    if get_spec(dataset).family != 'pointmaze':
        raise UserError(f'the oracle rows steer a point by its xy velocity; {dataset} is no PointMaze dataset')
    t0 = time.time()
    envs, resets, task_of = protocol_episodes(dataset, tasks, episodes_per_task, seed)
    seed_env_noise(seed)  # the protocol's start/goal noise
    for env, kw in zip(envs, resets, strict=True):
        env.reset(**kw)
    geometry = MazeGeometry.from_env(envs[0])
    rng = np.random.default_rng([seed, 1])
    active, success = np.ones(len(envs), bool), np.zeros(len(envs), bool)
    length = np.zeros(len(envs), np.int64)
    for _ in tqdm(range(get_spec(dataset).eval_max_steps), desc='oracle', unit='step', disable=not show_progress):
        for i in np.flatnonzero(active):
            u = envs[i].unwrapped
            action = oracle_action(geometry, u.get_xy(), u.cur_goal_xy, noise, rng)
            _, _, terminated, truncated, info = envs[i].step(action)
            length[i] += 1
            if terminated or truncated:
                active[i], success[i] = False, bool(info['success'])
        if not active.any():
            break
    for env in envs:
        env.close()
    per_task = {f'task{t}': percent(100.0 * success[task_of == t].mean()) for t in tasks}
    return {
        'per_task_success': per_task,
        'overall_success': percent(np.mean(list(per_task.values()))),
        'mean_length': float(length.mean()),
        'noise': float(noise),
        'episodes': len(resets),
        'eval_minutes': (time.time() - t0) / 60,
    }
