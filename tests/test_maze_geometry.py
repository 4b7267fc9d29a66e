"""The table oracle gives the env's own `get_oracle_subgoal` answer."""

import numpy as np
import pytest

from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.evaluation.protocol import make_eval_env


@pytest.mark.parametrize('dataset', ['pointmaze-medium-navigate-v0', 'pointmaze-teleport-navigate-v0'])
def test_oracle_table_matches_env(dataset):
    env = make_eval_env(dataset)
    u = env.unwrapped
    geo = MazeGeometry.from_env(env)
    rng = np.random.default_rng(0)
    for _ in range(300):
        a = geo.free_cells[rng.integers(len(geo.free_cells))]
        b = geo.free_cells[rng.integers(len(geo.free_cells))]
        start = geo.ij_to_xy(a) + rng.uniform(-1.9, 1.9, 2)
        goal = geo.ij_to_xy(b) + rng.uniform(-1.9, 1.9, 2)
        expected, _ = u.get_oracle_subgoal(start, goal)
        np.testing.assert_allclose(geo.oracle_subgoal(start, goal), expected)
    env.close()


def test_cells_and_walls():
    m = np.array([[1, 1, 1, 1], [1, 0, 0, 1], [1, 1, 0, 1], [1, 1, 1, 1]])
    geo = MazeGeometry(m, maze_unit=4.0, offset=(4.0, 4.0))
    assert geo.free_cells == [(1, 1), (1, 2), (2, 2)]
    assert geo.dist[geo.cell_index((1, 1)), geo.cell_index((2, 2))] == 2
    assert geo.cells_at_distance((1, 1), 2) == [(2, 2)]
    xy = geo.ij_to_xy((1, 1))
    np.testing.assert_allclose(xy, [0.0, 0.0])
    assert not geo.in_wall(xy[None])[0]
    assert geo.in_wall(np.array([[-4.0, 0.0], [100.0, 0.0]])).all()
