"""The data's motion on the protocol's episodes (evaluation/oracle.py, bench/oracle_rows.py)."""

import json
import os
import sys
import types

import numpy as np
import pytest

from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.errors import UserError
from mcplanner.evaluation.oracle import evaluate_oracle, oracle_action

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'bench'))
from oracle_rows import kept, planner_lengths  # noqa: E402


def test_oracle_action_is_the_unit_vector_to_the_subgoal_plus_clipped_noise():
    geo = MazeGeometry(np.array([[1, 1, 1, 1], [1, 0, 0, 1], [1, 1, 0, 1], [1, 1, 1, 1]]))
    start, goal = geo.ij_to_xy((1, 1)), geo.ij_to_xy((2, 2))  # the subgoal is cell (1, 2): 4 units along +x
    rng = np.random.default_rng(0)
    np.testing.assert_allclose(oracle_action(geo, start, goal, 0.0, rng), [1.0, 0.0], atol=1e-6)
    noisy = np.stack([oracle_action(geo, start, goal, 0.5, rng) for _ in range(2000)])
    assert noisy.min() >= -1.0 and noisy.max() <= 1.0
    # x: E[min(1 + 0.5 Z, 1)] = 1 - 0.5 E[max(-Z, 0)] = 1 - 0.5 / sqrt(2 pi) = 0.8005 (the clip at -1 is negligible)
    assert abs(noisy[:, 0].mean() - 0.8005) < 0.03 and abs(noisy[:, 1].mean()) < 0.05


def test_oracle_reaches_medium_goals_and_is_seeded():
    a = evaluate_oracle('pointmaze-medium-navigate-v0', (1, 2), 2, 3, 0.5, show_progress=False)
    b = evaluate_oracle('pointmaze-medium-navigate-v0', (1, 2), 2, 3, 0.5, show_progress=False)
    assert a['episodes'] == 4 and set(a['per_task_success']) == {'task1', 'task2'}
    assert a['overall_success'] == 100.0 and 20 < a['mean_length'] < 1000
    assert (a['mean_length'], a['per_task_success']) == (b['mean_length'], b['per_task_success'])


def test_oracle_refuses_a_dataset_without_a_maze():
    with pytest.raises(UserError, match='no PointMaze or AntMaze'):
        evaluate_oracle('cube-single-play-v0', (1,), 1, 0, 0.0)


def test_the_ant_rule_is_the_experts_torque_toward_the_oracle_subgoal(untrained_ant_expert):
    """AntMaze's rule: the expert's deterministic torques for (obs, the unit vector to the oracle subgoal), plus
    the noise, clipped; the episodes are the protocol's and seeded."""
    import gymnasium
    import ogbench.locomaze  # noqa: F401

    from mcplanner.data.registry import get_spec
    from mcplanner.evaluation.expert import maze_action_fn
    from mcplanner.evaluation.oracle import _rule
    from mcplanner.expert.envs import maze_policy
    from mcplanner.expert.train import load_expert

    env = gymnasium.make('antmaze-medium-v0')
    ob, _ = env.reset(seed=0)
    geometry = MazeGeometry.from_env(env)
    sac, actor, record = load_expert(untrained_ant_expert)
    u = env.unwrapped
    direction = geometry.oracle_direction(u.get_xy(), u.cur_goal_xy).astype(np.float32)
    clean = np.asarray(maze_policy(sac, actor)(ob[None].astype(np.float32), direction[None]))
    spec, steer, obs = get_spec('antmaze-medium-navigate-v0'), maze_action_fn(sac, actor, geometry), ob[None]
    quiet = _rule(spec, geometry, 0.0, np.random.default_rng(0), steer)([env], np.array([0]), obs)
    np.testing.assert_allclose(quiet, clean, atol=1e-6)
    noisy = _rule(spec, geometry, 0.2, np.random.default_rng(0), steer)([env], np.array([0]), obs)
    draw = np.random.default_rng(0).normal(0.0, 0.2, clean.shape)
    np.testing.assert_allclose(noisy, np.clip(clean + draw, -1.0, 1.0), atol=1e-6)
    env.close()
    assert record['step'] == 32
    a = evaluate_oracle('antmaze-medium-navigate-v0', (1,), 1, 0, 0.2, False, expert_dir=untrained_ant_expert)
    b = evaluate_oracle('antmaze-medium-navigate-v0', (1,), 1, 0, 0.2, False, expert_dir=untrained_ant_expert)
    assert a['expert'] == {'dir': untrained_ant_expert, 'step': 32} and a['episodes'] == 1
    assert 1 <= a['mean_length'] <= 1000 and a['mean_length'] == b['mean_length']


def test_planner_lengths_only_reads_the_same_episodes(tmp_path):
    path = tmp_path / 'planners.json'
    row = {'overall_success_mean': 100.0, 'mean_length': 150.0, 'seeds': [0]}
    path.write_text(json.dumps({'eval_seed': 1, 'episodes_per_task': 50, 'seeds': [0], 'planners': {'model_out': row}}))
    assert planner_lengths(str(path), 1, 50, 200.0)['model_out']['length_over_data'] == 0.75
    assert planner_lengths(str(path), 0, 50, 200.0) == {}
    assert planner_lengths(str(tmp_path / 'absent.json'), 1, 50, 200.0) == {}


def test_a_mazes_oracle_rows_are_shared_and_an_ant_row_only_with_its_expert():
    point = {'oracle': {'mean_length': 1.0}}
    ant = {'oracle': {'mean_length': 2.0, 'expert': {'dir': 'runs/experts/ant', 'step': 400000}}}
    rows = {'pointmaze-giant-navigate-v0': {'oracles': point}, 'antmaze-giant-navigate-v0': {'oracles': ant}}
    out = {'datasets': rows}
    args = types.SimpleNamespace(expert='runs/experts/ant')
    assert kept(out, 'pointmaze-giant-stitch-v0', args) is point  # the same maze: the same episodes
    assert kept(out, 'antmaze-giant-stitch-v0', args) is ant
    assert kept(out, 'antmaze-giant-stitch-v0', types.SimpleNamespace(expert='runs/experts/other')) is None
    assert kept(out, 'pointmaze-medium-navigate-v0', args) is None
