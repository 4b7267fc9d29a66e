"""The data's motion on the protocol's episodes (evaluation/oracle.py, bench/oracle_rows.py)."""

import json
import os
import sys

import numpy as np
import pytest

from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.errors import UserError
from mcplanner.evaluation.oracle import evaluate_oracle, oracle_action

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'bench'))
from oracle_rows import planner_lengths  # noqa: E402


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


def test_oracle_refuses_a_non_pointmaze_dataset():
    with pytest.raises(UserError, match='no PointMaze'):
        evaluate_oracle('antmaze-medium-navigate-v0', (1,), 1, 0, 0.2)


def test_planner_lengths_only_reads_the_same_episodes(tmp_path):
    path = tmp_path / 'planners.json'
    row = {'overall_success_mean': 100.0, 'mean_length': 150.0, 'seeds': [0]}
    path.write_text(json.dumps({'eval_seed': 1, 'episodes_per_task': 50, 'seeds': [0], 'planners': {'model_out': row}}))
    assert planner_lengths(str(path), 1, 50, 200.0)['model_out']['length_over_data'] == 0.75
    assert planner_lengths(str(path), 0, 50, 200.0) == {}
    assert planner_lengths(str(tmp_path / 'absent.json'), 1, 50, 200.0) == {}
