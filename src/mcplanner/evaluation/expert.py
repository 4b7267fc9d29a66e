"""`mcplanner expert eval ant`: how well the expert follows commanded directions, and how often it reaches goals
in an AntMaze when steered by the maze's oracle subgoals (the way the datasets are collected, without noise)."""

import time

import gymnasium
import jax
import numpy as np
from tqdm import tqdm

from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.expert.envs import make_directional_ant, maze_policy, unit
from mcplanner.expert.sac import policy


def direction_following(sac, actor, episodes=5, steps=1000, seed=0):
    """Mean speed along the commanded direction and mean cosine between the commanded and the actual motion."""
    env = make_directional_ant(max_episode_steps=steps)
    np.random.seed(seed)
    speeds, cosines, falls = [], [], 0
    dt = env.unwrapped.dt
    key = jax.random.PRNGKey(seed)
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        for _ in range(steps):
            action = np.asarray(policy(sac, actor, obs[None].astype(np.float32), key, deterministic=True))[0]
            z = obs[-2:]
            xy0 = env.unwrapped.data.qpos[:2].copy()
            obs, reward, terminated, truncated, _ = env.step(action)
            move = env.unwrapped.data.qpos[:2] - xy0
            speeds.append(reward / dt)
            cosines.append(float(move @ z / (np.linalg.norm(move) + 1e-9)))
            if terminated:
                falls += 1
            if terminated or truncated:
                break
    env.close()
    return {
        'speed_along_direction': float(np.mean(speeds)),
        'mean_cosine': float(np.mean(cosines)),
        'falls': falls,
        'episodes': episodes,
    }


def maze_action_fn(sac, actor, geometry):
    """obs [E, 29], goal_xy [E, 2] -> expert actions [E, 8] toward each env's oracle subgoal."""

    def act(obs, goal_xy):
        xy = obs[:, :2]
        sub = np.stack([geometry.oracle_subgoal(p, g) for p, g in zip(xy, goal_xy, strict=True)])
        return expert(obs, unit(sub - xy))

    expert = maze_policy(sac, actor)
    return act


def maze_success(sac, actor, maze='antmaze-medium-v0', episodes=50, max_steps=1000, seed=0, show_progress=True):
    """Navigate protocol without noise: init in a random free cell, goal in a random vertex cell; success is the
    env's `info['success']` (xy within 0.5 of the goal) before the time limit."""
    import ogbench.locomaze  # noqa: F401

    env = gymnasium.make(maze, terminate_at_goal=True, max_episode_steps=max_steps)
    geometry = MazeGeometry.from_env(env)
    act = maze_action_fn(sac, actor, geometry)
    rng = np.random.default_rng(seed)
    np.random.seed(seed)
    cells, vertices = geometry.free_cells, geometry.vertex_cells()
    successes, lengths = [], []
    t0 = time.time()
    for ep in tqdm(range(episodes), desc=f'expert in {maze}', unit='ep', disable=not show_progress):
        init_ij = cells[rng.integers(len(cells))]
        goal_ij = vertices[rng.integers(len(vertices))]
        obs, _ = env.reset(seed=seed + ep, options=dict(task_info=dict(init_ij=init_ij, goal_ij=goal_ij)))
        goal_xy = np.asarray(env.unwrapped.cur_goal_xy, np.float64)
        success, steps = False, 0
        while steps < max_steps:
            obs, _, terminated, truncated, info = env.step(act(obs[None], goal_xy[None])[0])
            steps += 1
            if terminated or truncated:
                success = bool(info['success'])
                break
        successes.append(success)
        lengths.append(steps)
    env.close()
    return {
        'maze': maze,
        'maze_success_percent': 100.0 * float(np.mean(successes)),
        'episodes': episodes,
        'mean_length': float(np.mean(lengths)),
        'minutes': round((time.time() - t0) / 60, 2),
    }
