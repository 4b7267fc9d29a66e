"""Line of sight through the data's support: the occupancy grid, the segment check, and the waypoint choice."""

import jax.numpy as jnp
import numpy as np
import pytest

from mcplanner.control import sight as sight_lib
from mcplanner.control import waypoints as choice
from mcplanner.data import support
from mcplanner.data.normalizer import Normalizer
from mcplanner.errors import UserError
from test_waypoints import PM

IDENTITY = Normalizer(
    obs_mean=np.zeros(2, np.float32),
    obs_std=np.ones(2, np.float32),
    act_mean=np.zeros(1, np.float32),
    act_std=np.ones(1, np.float32),
)


def l_shaped_rows():
    """Data along an L: the corridor y in [0, 1), x in [0, 4), then x in [3, 4), y in [0, 4)."""
    g = np.arange(0.05, 4.0, 0.1)
    bottom = np.stack(np.meshgrid(g, g[:10]), -1).reshape(-1, 2)
    right = np.stack(np.meshgrid(g[30:], g), -1).reshape(-1, 2)
    return np.concatenate([bottom, right])


def test_grid_marks_exactly_the_visited_cells_with_a_free_margin():
    occupied, origin = support.grid(np.array([[0.1, 0.1], [1.2, 0.3], [1.3, 0.2]]), cell=0.5)
    np.testing.assert_allclose(origin, [-0.5, -0.5])
    assert occupied.shape == (5, 3)
    np.testing.assert_array_equal(np.argwhere(occupied), [[1, 1], [3, 1]])
    with pytest.raises(ValueError, match='finite'):
        support.grid(np.array([[0.0, np.nan]]))


def test_segments_along_the_corridor_are_in_sight_the_corner_cut_is_not():
    occupied, origin = support.grid(l_shaped_rows(), cell=0.5)
    s = sight_lib.make(occupied, origin, 0.5, IDENTITY)
    a = jnp.array([[0.5, 0.5], [0.5, 0.5], [3.5, 0.5], [0.5, 0.5]])
    b = jnp.array([[3.5, 0.5], [3.5, 3.5], [3.5, 3.5], [9.0, 0.5]])
    # along the bottom, up the right side: in sight; the diagonal through the corner's wall, and a point beyond
    # the grid: not.
    np.testing.assert_array_equal(sight_lib.in_sight(s, a, b), [True, False, True, False])
    # Normalized inputs are mapped back to raw xy with the normalizer's mean and std.
    scaled = Normalizer(np.ones(2, np.float32), np.full(2, 2.0, np.float32), IDENTITY.act_mean, IDENTITY.act_std)
    t = sight_lib.make(occupied, origin, 0.5, scaled)
    np.testing.assert_array_equal(sight_lib.in_sight(t, (a - 1.0) / 2.0, (b - 1.0) / 2.0), [True, False, True, False])


def test_choose_with_sight_routes_round_the_corner():
    occupied, origin = support.grid(l_shaped_rows(), cell=0.5)
    s = sight_lib.make(occupied, origin, 0.5, IDENTITY)
    points = jnp.array([[3.5, 0.5], [2.0, 0.5], [3.5, 2.0]])
    obs, goal = jnp.array([[0.5, 0.5]]), jnp.array([[3.5, 3.5]])  # 42 steps by the line, 60 round the corner
    blind, *_ = choice.choose(PM, None, obs, goal, points, reach=45.0)
    np.testing.assert_allclose(blind[0], goal[0])  # the critic's straight line says the goal is within reach
    target, dist, _ = choice.choose(PM, None, obs, goal, points, reach=45.0, sight=s)
    # Out of sight: the goal goes through a waypoint; [3.5, 2.0] is nearest the goal but behind the corner,
    # so the corner [3.5, 0.5] (30 steps away) is the target.
    np.testing.assert_allclose(target[0], [3.5, 0.5])
    np.testing.assert_allclose(dist[0], 30.0, rtol=1e-3)
    # From the corner the goal is in sight and within reach: the goal itself.
    target, *_ = choice.choose(PM, None, jnp.array([[3.5, 0.5]]), goal, points, reach=45.0, sight=s)
    np.testing.assert_allclose(target[0], goal[0])


def test_support_is_saved_and_a_corrupt_file_is_refused(tmp_path):
    occupied, origin = support.grid(l_shaped_rows())
    support.save(str(tmp_path), occupied, origin)
    got = support.load(str(tmp_path))
    np.testing.assert_array_equal(got[0], occupied)
    np.testing.assert_allclose(got[1], origin)
    assert got[2] == support.CELL
    (tmp_path / support.FILE).write_bytes(b'not an npz')
    with pytest.raises(UserError, match='delete it and rerun'):
        support.load(str(tmp_path))


def test_graph_edges_and_last_hops_out_of_sight_are_dropped():
    from mcplanner.control import waypoint_graph

    occupied, origin = support.grid(l_shaped_rows(), cell=0.5)
    s = sight_lib.make(occupied, origin, 0.5, IDENTITY)
    points = np.array([[1.5, 0.5], [3.5, 0.5], [3.5, 2.5]], np.float32)  # A, the corner C, B
    blind = waypoint_graph.graph_distances(PM, None, points, edge=30.0)
    np.testing.assert_allclose(blind[0, 2], 10 * np.sqrt(8.0), rtol=1e-3)  # A -> B across the inner corner
    seen = waypoint_graph.graph_distances(PM, None, points, edge=30.0, sight=s)
    np.testing.assert_allclose(seen[0, 2], 40.0, rtol=1e-3)  # round it: A -> C -> B
    np.testing.assert_allclose(seen[0, 1], 20.0, rtol=1e-3)
    # A goal inside the corner's wall (where the data never was): every last hop to it is out of sight, though
    # the critic puts it 10 steps from B and 22 from A.
    goal = np.array([[2.5, 2.5]], np.float32)
    to_goal = waypoint_graph.distance_to_goals(PM, None, points, seen, goal, edge=30.0, sight=s)
    assert (to_goal >= waypoint_graph.UNCONNECTED).all()
    goal = np.array([[3.5, 3.5]], np.float32)
    to_goal = waypoint_graph.distance_to_goals(PM, None, points, seen, goal, edge=30.0, sight=s)
    np.testing.assert_allclose(to_goal[0], [50.0, 30.0, 10.0], rtol=1e-3)  # A -> C -> B -> goal


def test_training_saves_the_grid_and_ensure_rebuilds_it_for_older_runs(tiny_run, data_dir, tmp_path):
    saved = support.load(tiny_run)
    assert saved is not None and saved[0].any()
    old = tmp_path / 'old_run'
    old.mkdir()
    got = support.ensure(str(old), 'pointmaze-medium-navigate-v0', dataset_dir=data_dir)
    np.testing.assert_array_equal(got[0], saved[0])
    np.testing.assert_allclose(got[1], saved[1])
    assert got[2] == saved[2] == support.CELL
