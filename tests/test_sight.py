"""Line of sight through the data's support: the occupancy grid, the segment check, and the waypoint choice."""

import os

import jax.numpy as jnp
import numpy as np
import pytest

from mcplanner.data.normalizer import Normalizer
from mcplanner.planners.routing import Routing
from mcplanner.planners.routing import graph as waypoint_graph
from mcplanner.planners.routing import sight as sight_lib
from mcplanner.planners.routing import target as choice
from mcplanner.planners.routing.run_files import RunFiles
from mcplanner.training.components import load_trained
from test_waypoints import PM

IDENTITY = Normalizer(
    obs_mean=np.zeros(2, np.float32),
    obs_std=np.ones(2, np.float32),
    act_mean=np.zeros(1, np.float32),
    act_std=np.ones(1, np.float32),
)


def l_shaped_rows(size=4.0, width=1.0):
    """Data along an L (default): the corridor y in [0, width), x in [0, size), then x in [size - width, size),
    y in [0, size), on a 0.1 lattice."""
    g = np.arange(0.05, size, 0.1)
    n = round(width / 0.1)
    bottom = np.stack(np.meshgrid(g, g[:n]), -1).reshape(-1, 2)
    right = np.stack(np.meshgrid(g[len(g) - n :], g), -1).reshape(-1, 2)
    return np.concatenate([bottom, right])


def test_grid_marks_exactly_the_visited_cells_with_a_free_margin():
    occupied, origin = sight_lib.grid(np.array([[0.1, 0.1], [1.2, 0.3], [1.3, 0.2]]), cell=0.5)
    np.testing.assert_allclose(origin, [-0.5, -0.5])
    assert occupied.shape == (5, 3)
    np.testing.assert_array_equal(np.argwhere(occupied), [[1, 1], [3, 1]])
    with pytest.raises(ValueError, match='finite'):
        sight_lib.grid(np.array([[0.0, np.nan]]))


def test_segments_along_the_corridor_are_in_sight_the_corner_cut_is_not():
    occupied, origin = sight_lib.grid(l_shaped_rows(), cell=0.5)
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
    occupied, origin = sight_lib.grid(l_shaped_rows(), cell=0.5)
    s = sight_lib.make(occupied, origin, 0.5, IDENTITY)
    points = jnp.array([[3.5, 0.5], [2.0, 0.5], [3.5, 2.0]])
    obs, goal = jnp.array([[0.5, 0.5]]), jnp.array([[3.5, 3.5]])  # 42 steps by the line, 60 round the corner
    blind, *_ = choice.choose(PM, None, obs, goal, Routing(waypoints=points), 45.0, 0.0)
    np.testing.assert_allclose(blind[0], goal[0])  # the critic's straight line says the goal is within reach
    target, dist, _ = choice.choose(PM, None, obs, goal, Routing(waypoints=points, sight=s), 45.0, 0.0)
    # Out of sight: the goal goes through a waypoint; [3.5, 2.0] is nearest the goal but behind the corner,
    # so the corner [3.5, 0.5] (30 steps away) is the target.
    np.testing.assert_allclose(target[0], [3.5, 0.5])
    np.testing.assert_allclose(dist[0], 30.0, rtol=1e-3)
    # From the corner the goal is in sight and within reach: the goal itself.
    target, *_ = choice.choose(PM, None, jnp.array([[3.5, 0.5]]), goal, Routing(waypoints=points, sight=s), 45.0, 0.0)
    np.testing.assert_allclose(target[0], goal[0])


def test_graph_edges_and_last_hops_out_of_sight_are_dropped():
    occupied, origin = sight_lib.grid(l_shaped_rows(), cell=0.5)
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
    assert (to_goal >= choice.NO_ROUTE).all()
    goal = np.array([[3.5, 3.5]], np.float32)
    to_goal = waypoint_graph.distance_to_goals(PM, None, points, seen, goal, edge=30.0, sight=s)
    np.testing.assert_allclose(to_goal[0], [50.0, 30.0, 10.0], rtol=1e-3)  # A -> C -> B -> goal


def test_goal_slack_leaves_out_only_the_segments_last_units():
    occupied, origin = sight_lib.grid(l_shaped_rows(), cell=0.5)
    s = sight_lib.make(occupied, origin, 0.5, IDENTITY, goal_slack=0.5)
    a = jnp.array([[0.5, 0.5], [0.5, 0.5]])
    # A goal 0.2 beyond the bottom corridor's last visited cell (y < 1.0): the segment leaves the support 0.47 from
    # it. The corner's wall [2.5, 2.5] is still out of sight: the segment crosses cells far from it.
    b = jnp.array([[2.0, 1.2], [2.5, 2.5]])
    np.testing.assert_array_equal(sight_lib.in_sight(s, a, b), [False, False])
    np.testing.assert_array_equal(sight_lib.in_sight(s, a, b, end_slack=0.5), [True, False])
    np.testing.assert_array_equal(sight_lib.in_sight(s, a, b, end_slack=0.4), [False, False])
    np.testing.assert_array_equal(sight_lib.goal_in_sight(s, a, b), [True, False])
    # Without slack every point is checked, the end itself too: only (2.0, 1.01) of this segment leaves the support.
    np.testing.assert_array_equal(sight_lib.in_sight(s, a[:1], jnp.array([[2.0, 1.01]])), [False])


def test_erode_frees_the_cells_within_the_margin_of_a_free_one():
    block = np.zeros((7, 7), bool)
    block[1:6, 1:6] = True  # a 5 x 5 block of 0.5 cells inside a free border
    np.testing.assert_array_equal(sight_lib.erode(block, 0.5, 0.0), block)
    inner = np.zeros_like(block)
    inner[2:5, 2:5] = True
    np.testing.assert_array_equal(sight_lib.erode(block, 0.5, 0.5), inner)  # one cell off each side
    # margin 1.0: cell (2, 3) is 2 cells (1.0 units) from the free (0, 3); only the centre, 3 cells from any, stays
    np.testing.assert_array_equal(np.argwhere(sight_lib.erode(block, 0.5, 1.0)), [[3, 3]])
    with pytest.raises(ValueError, match='sight_margin'):
        sight_lib.make(block, np.zeros(2), 0.5, IDENTITY, margin=-1.0)


def test_sight_margin_keeps_segments_off_the_supports_edge_except_near_their_ends():
    occupied, origin = sight_lib.grid(l_shaped_rows(9.0, 3.0), cell=0.5)  # corridors 3 units wide
    plain = sight_lib.make(occupied, origin, 0.5, IDENTITY)
    kept = sight_lib.make(occupied, origin, 0.5, IDENTITY, margin=0.5)
    a = jnp.array([[1.0, 1.5], [1.5, 0.25], [0.5, 0.25], [4.0, 1.5]])
    # down the bottom corridor's middle; along its edge, 0.25 from it; from a start pressed to the corner, out to
    # the middle; round the inner corner (6, 3) through the wall
    b = jnp.array([[7.5, 1.5], [5.5, 0.25], [3.0, 1.5], [7.5, 6.0]])
    np.testing.assert_array_equal(sight_lib.in_sight(plain, a, b), [True, True, True, False])
    # The edge-hugging segment is out of sight with the margin; the one from the corner is not: its points within
    # 1.0 (twice the margin) of the start are checked against the plain support only.
    np.testing.assert_array_equal(sight_lib.in_sight(kept, a, b), [True, False, True, False])
    # A short one along the edge, every point within 1.0 of one of its ends: in sight.
    np.testing.assert_array_equal(sight_lib.in_sight(kept, a[1:2], jnp.array([[2.6, 0.25]])), [True])


def test_a_goal_beyond_the_support_joins_the_graph_with_goal_slack():
    occupied, origin = sight_lib.grid(l_shaped_rows(), cell=0.5)
    points = np.array([[1.5, 0.5], [3.5, 0.5], [3.5, 2.5]], np.float32)  # A, the corner C, B
    goal = np.array([[3.5, 4.3]], np.float32)  # past the right corridor's end (y < 4.0), 1.8 from B
    for slack, expect in ((0.0, None), (0.5, [58.0, 38.0, 18.0])):  # A -> C -> B -> goal
        s = sight_lib.make(occupied, origin, 0.5, IDENTITY, goal_slack=slack)
        seen = waypoint_graph.graph_distances(PM, None, points, edge=30.0, sight=s)
        to_goal = waypoint_graph.distance_to_goals(PM, None, points, seen, goal, edge=30.0, sight=s)
        if expect is None:
            assert (to_goal >= choice.NO_ROUTE).all()  # no last hop: the router falls back to the critic's estimate
        else:
            np.testing.assert_allclose(to_goal[0], expect, rtol=1e-3)
        # From B the goal is 18 steps away, within reach: in sight only with the slack.
        routing = Routing(points, sight=s)
        target, *_ = choice.choose(PM, None, jnp.asarray(points[2:]), jnp.asarray(goal), routing, 45.0, 0.0)
        np.testing.assert_allclose(target[0], goal[0] if expect else points[2])


def test_the_run_files_grid_is_the_datas_and_is_kept(tiny_run, data_dir):
    from mcplanner.data import files

    run = RunFiles(load_trained(tiny_run))
    occupied, origin, cell = run.support()
    train, _ = files.load_pair('pointmaze-medium-navigate-v0', data_dir)
    expect, expect_origin = sight_lib.grid(train['observations'])
    np.testing.assert_array_equal(occupied, expect)
    np.testing.assert_allclose(origin, expect_origin)
    assert cell == sight_lib.CELL
    assert os.path.exists(os.path.join(tiny_run, 'routing', 'support.npz'))


def test_a_corrupt_run_file_is_refused_with_the_fix(tiny_run, tmp_path):
    import shutil

    from mcplanner.errors import UserError

    copy = str(tmp_path / 'run')
    shutil.copytree(tiny_run, copy)
    run = RunFiles(load_trained(copy))
    run.support()
    with open(os.path.join(copy, 'routing', 'support.npz'), 'wb') as f:
        f.write(b'not an npz')
    with pytest.raises(UserError, match='support.npz is unreadable.*delete it and rerun'):
        RunFiles(load_trained(copy)).support()
