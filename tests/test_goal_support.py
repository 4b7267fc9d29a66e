"""bench/goal_support.py: which protocol goals lie outside the data's visited xy bins, and how far."""

import os
import sys

import numpy as np
import pytest

from mcplanner.errors import UserError
from mcplanner.evaluation.protocol import make_eval_env, protocol_resets
from mcplanner.planners.routing import sight
from test_sight import l_shaped_rows

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'bench'))
from goal_support import main, protocol_goals, support_gaps  # noqa: E402


def test_support_gaps_are_the_distances_to_the_nearest_visited_bin_centre():
    occupied, origin = sight.grid(l_shaped_rows(), cell=0.5)
    xy = np.array([[2.0, 1.2], [0.6, 0.4], [2.5, 2.5], [9.0, 0.5]])
    outside, gap = support_gaps(occupied, origin, 0.5, xy)
    np.testing.assert_array_equal(outside, [True, False, True, True])
    # [2.0, 1.2]: the bottom corridor's top bins are centred at y 0.75, x 1.75 or 2.25; [2.5, 2.5]: the right
    # corridor's left bins at x 3.25; [9, 0.5], beyond the grid: the corner's bins at x 3.75, y 0.25 or 0.75.
    expect = [np.hypot(0.25, 0.45), 0.0, np.hypot(0.75, 0.25), np.hypot(5.25, 0.25)]
    np.testing.assert_allclose(gap, expect, rtol=1e-9)


def test_protocol_goals_are_the_evaluations_goals():
    goals, tasks = protocol_goals('pointmaze-medium-navigate-v0', 2, 1)
    np.testing.assert_array_equal(tasks, [1, 1, 2, 2, 3, 3, 4, 4, 5, 5])
    np.random.seed(1)  # as run_planned_episodes seeds it; each episode its own env, as the closed loop makes them
    again = [
        make_eval_env('pointmaze-medium-navigate-v0').reset(**kw)[1]['goal'][:2]
        for kw, _ in protocol_resets(range(1, 6), 2, 1)
    ]
    np.testing.assert_allclose(goals, np.asarray(again))


def test_the_cli_writes_per_task_counts_and_refuses_a_dataset_without_a_maze(data_dir, tmp_path):
    out = tmp_path / 'g.json'
    row = main(
        [
            '--datasets',
            'pointmaze-medium-navigate-v0',
            '--eval-seeds',
            '0',
            '--episodes',
            '2',
            '--dataset-dir',
            str(data_dir),
            '--out',
            str(out),
        ]
    )
    seed0 = row['datasets']['pointmaze-medium-navigate-v0']['0']
    counts = list(seed0['per_task_outside'].values())
    assert len(counts) == 5 and all(0 <= c <= 2 for c in counts)
    assert seed0['outside_fraction'] == pytest.approx(sum(counts) / 10)
    assert (seed0['max_gap'] > 0) == (sum(counts) > 0) and out.exists()
    with pytest.raises(UserError, match='cube-single-play-v0.*maze'):
        main(['--datasets', 'cube-single-play-v0'])
