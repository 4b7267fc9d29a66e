"""Waypoints: the stored sample of training states, and the critic's choice of the coarse level's goal."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mcplanner.configs import PlannerConfig
from mcplanner.control import waypoints as choice
from mcplanner.control.hierarchy import hierarchical_plan
from mcplanner.data import waypoints
from mcplanner.errors import UserError
from mcplanner.planners.mcplanner import PlannerModel

GAMMA = 0.99
STEPS_PER_UNIT = 10.0


@dataclasses.dataclass(frozen=True)
class StepsCritic:
    """V(s, g) = -(1 - gamma^d) / (1 - gamma) with d = 10 ||s - g||: steps_to_goal returns d exactly."""

    def apply(self, params, s, g):
        d = STEPS_PER_UNIT * jnp.linalg.norm(s - g, axis=-1)
        return -(1.0 - GAMMA**d) / (1.0 - GAMMA)


@dataclasses.dataclass(frozen=True)
class StillGCTM:
    """G(x, t, s) = x: plans are their prior (the line) plus the latent."""

    def G(self, params, x, t, s, cond):
        return x


PM = PlannerModel(gctm=StillGCTM(), critic_net=StepsCritic(), obs_dim=2, act_dim=1, horizon=8, discount=GAMMA)


def test_near_goal_is_kept_far_goal_goes_to_the_reachable_waypoint_nearest_it():
    points = jnp.array([[1.0, 0.0], [2.0, 0.0], [3.5, 0.0], [2.0, 2.0]])  # 10, 20, 35, 28 steps from the origin
    obs = jnp.zeros((3, 2))
    goal = jnp.array([[1.5, 0.0], [6.0, 0.0], [0.0, 6.0]])
    target, dist, _ = choice.choose(PM, None, obs, goal, points, reach=30.0)
    # 15 steps: within reach, the goal itself.
    np.testing.assert_allclose(target[0], goal[0], atol=1e-6)
    np.testing.assert_allclose(dist[0], 15.0, rtol=1e-3)
    # 60 steps along x: of the reachable (10, 20, 28 steps), [2, 0] is nearest the goal (40 steps).
    np.testing.assert_allclose(target[1], [2.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(dist[1], 20.0, rtol=1e-3)
    # 60 steps along y: [2, 2] (28 steps away, 44.7 from the goal) beats [1, 0] (60.8) and [2, 0] (63.2).
    np.testing.assert_allclose(target[2], [2.0, 2.0], atol=1e-6)
    np.testing.assert_allclose(dist[2], STEPS_PER_UNIT * np.sqrt(8.0), rtol=1e-3)


def test_without_a_reachable_waypoint_the_shortest_route_through_one_wins():
    points = jnp.array([[5.0, 0.0], [5.0, 5.0]])
    target, dist, _ = choice.choose(PM, None, jnp.zeros((1, 2)), jnp.array([[10.0, 0.0]]), points, reach=20.0)
    np.testing.assert_allclose(target[0], [5.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(dist[0], 50.0, rtol=1e-3)


def test_travel_bound_lifts_the_critics_short_estimates():
    # StepsCritic says 10 steps per normalized unit; with xy std 10 that is 1 step per raw unit, where an agent
    # makes at most 0.1 units a step: the goal 6 units away is 6 steps (within reach 30) by the critic, 60 under
    # the bound, so a waypoint takes its place.
    short = PM
    points = jnp.array([[2.0, 0.0]])
    obs, goal = jnp.zeros((1, 2)), jnp.array([[0.6, 0.0]])  # 6 steps by StepsCritic (10 per unit)
    target, dist, _ = choice.choose(short, None, obs, goal, points, reach=30.0)
    np.testing.assert_allclose(target, goal, atol=1e-6)
    np.testing.assert_allclose(dist, [6.0], rtol=1e-3)
    bound = (jnp.array([10.0, 10.0]), 0.1)  # xy std 10: normalized 0.6 is 6 units, 60 steps at 0.1 a step
    target, dist, _ = choice.choose(short, None, obs, goal, points, reach=30.0, bound=bound)
    np.testing.assert_allclose(target, points, atol=1e-6)  # 20 units to the waypoint: 200 steps, none reachable
    np.testing.assert_allclose(dist, [200.0], rtol=1e-3)


def test_hierarchy_plans_to_the_waypoint():
    pc = PlannerConfig(num_candidates=2, top_m=1, refine_steps=0, beta=0.0, waypoint_reach=30)
    obs = jnp.zeros((2, 2))
    goal = jnp.array([[6.0, 0.0], [0.5, 0.0]])  # 60 steps (beyond reach) and 5 steps
    points = jnp.array([[0.2, 0.0], [9.0, 9.0]])  # 2 steps away: within one dense window of H - 1 = 7
    dense, coarse, stride, subgoal, _ = hierarchical_plan(
        PM, {}, None, obs, goal, jax.random.PRNGKey(0), pc=pc, sigma=0.0, strides=(1, 4), waypoints=points
    )
    np.testing.assert_allclose(subgoal, [[0.2, 0.0], [0.5, 0.0]], atol=1e-6)
    # The dense plan is the line from the state to that subgoal (StillGCTM, sigma 0).
    np.testing.assert_allclose(dense.states[:, -1], subgoal, atol=1e-6)
    without, *_ = hierarchical_plan(PM, {}, None, obs, goal, jax.random.PRNGKey(0), pc=pc, sigma=0.0, strides=(1, 4))
    assert float(jnp.abs(without.states[0, -1] - jnp.array([0.2, 0.0])).max()) > 0.1


def test_draw_save_load_and_corrupt_file(tmp_path):
    obs = np.arange(200, dtype=np.float32).reshape(100, 2)
    drawn = waypoints.draw(obs, 30, seed=1)
    assert drawn.shape == (30, 2) and len({tuple(r) for r in drawn}) == 30
    assert {tuple(r) for r in drawn} <= {tuple(r) for r in obs}
    np.testing.assert_array_equal(drawn, waypoints.draw(obs, 30, seed=1))
    assert waypoints.load(str(tmp_path)) is None
    waypoints.save(str(tmp_path), drawn)
    np.testing.assert_array_equal(waypoints.load(str(tmp_path)), drawn)
    (tmp_path / waypoints.FILE).write_bytes(b'not an npz')
    with pytest.raises(UserError, match='waypoints.npz is unreadable'):
        waypoints.load(str(tmp_path))


def test_training_saves_waypoints_and_ensure_draws_them_for_older_runs(tiny_run, data_dir, tmp_path):
    saved = waypoints.load(tiny_run)
    assert saved is not None and saved.shape[1] == 2
    from mcplanner.data import files

    train, _ = files.load_pair('pointmaze-medium-navigate-v0', data_dir)
    assert {tuple(r) for r in saved[:50]} <= {tuple(r) for r in train['observations']}
    np.testing.assert_array_equal(waypoints.ensure(tiny_run, 'pointmaze-medium-navigate-v0', 16), saved[:16])
    old = tmp_path / 'old_run'
    old.mkdir()
    got = waypoints.ensure(str(old), 'pointmaze-medium-navigate-v0', 16, dataset_dir=data_dir)
    assert got.shape == (16, 2)
    np.testing.assert_array_equal(waypoints.load(str(old))[:16], got)


def test_cover_spreads_over_the_space_where_random_rows_pile_up():
    # 1000 rows at x = 0 (an agent hovering at its goal) and one at each of x = 1..10: farthest-point sampling takes
    # each distinct place once before any repeat; a uniform draw of 11 rows is almost all zeros.
    obs = np.concatenate([np.zeros((1000, 2)), np.stack([np.arange(1, 11), np.zeros(10)], 1)]).astype(np.float32)
    got = waypoints.cover(obs, 11, seed=0)
    assert sorted(got[:, 0].tolist()) == list(range(11))
    assert (got[:, 1] == 0).all()
    # Prefixes are farthest-point samples themselves: after the first row, the second is the farthest from it.
    first = got[0, 0]
    assert got[1, 0] == (10.0 if first < 5 else 0.0)
    # `dims` restricts the distance to the leading coordinates (a maze's xy): a third coordinate that varies
    # among the hovering rows is ignored there, so the cover still takes each x once.
    noisy = np.concatenate([obs, np.random.default_rng(0).normal(size=(len(obs), 1)).astype(np.float32)], 1)
    assert sorted(waypoints.cover(noisy, 11, seed=0, dims=2)[:, 0].tolist()) == list(range(11))
    assert len(np.unique(waypoints.cover(noisy, 11, seed=0)[:, 0])) < 11


def test_ensure_keeps_one_file_per_draw_and_rejects_unknown_draws(data_dir, tmp_path):
    run = tmp_path / 'run'
    run.mkdir()
    random = waypoints.ensure(str(run), 'pointmaze-medium-navigate-v0', 16, dataset_dir=data_dir)
    covered = waypoints.ensure(str(run), 'pointmaze-medium-navigate-v0', 16, dataset_dir=data_dir, method='cover')
    assert (run / waypoints.FILES['random']).exists() and (run / waypoints.FILES['cover']).exists()
    np.testing.assert_array_equal(waypoints.load(str(run)), waypoints.load(str(run), 'random'))
    np.testing.assert_array_equal(waypoints.load(str(run), 'cover')[:16], covered)
    assert not np.array_equal(random, covered)
    # The cover's nearest-neighbour gaps are even: its largest is at most a few times its median.
    from scipy.spatial import cKDTree

    pts = waypoints.load(str(run), 'cover')[:256]
    gap = cKDTree(pts).query(pts, k=2)[0][:, 1]
    assert gap.max() < 3 * np.median(gap)
    with pytest.raises(ValueError, match='waypoint_draw must be one of'):
        waypoints.ensure(str(run), 'pointmaze-medium-navigate-v0', 16, method='grid')


def test_graph_distances_go_around_a_gap_without_waypoints():
    from mcplanner.control import waypoint_graph

    # A U of waypoints 1 unit (10 steps) apart: down the left side, across the bottom, up the right side. The
    # critic (straight line) puts the two tops 20 steps apart; the graph, with hops of at most 10, goes round.
    left = [[0.0, 2.0], [0.0, 1.0], [0.0, 0.0]]
    right = [[1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0]]
    points = jnp.asarray(left + right)
    paths = waypoint_graph.graph_distances(PM, None, points, edge=10.5)
    np.testing.assert_allclose(paths[0, 6], 60.0, rtol=1e-4)  # 6 hops of 10
    np.testing.assert_allclose(paths[6, 0], 60.0, rtol=1e-4)
    np.testing.assert_allclose(paths[2, 4], 20.0, rtol=1e-4)
    # To a goal beside the right top: the waypoints' graph path plus the last hop; the left top is 60 + 5 away.
    goals = jnp.asarray([[2.0, 2.5], [50.0, 50.0]])
    to_goal = waypoint_graph.distance_to_goals(PM, None, points, paths, goals, edge=10.5)
    np.testing.assert_allclose(to_goal[0], [65.0, 55.0, 45.0, 35.0, 25.0, 15.0, 5.0], rtol=1e-4)
    # No waypoint within one hop of the second goal: every waypoint ranks by 1e6 + its direct estimate.
    direct = STEPS_PER_UNIT * np.linalg.norm(np.asarray(points) - 50.0, axis=-1)
    np.testing.assert_allclose(to_goal[1], waypoint_graph.UNCONNECTED + direct, rtol=1e-6)


def test_graph_routing_picks_the_waypoint_on_the_way_round():
    from mcplanner.control import waypoint_graph

    points = jnp.asarray([[0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0], [0.0, 2.0]])
    paths = waypoint_graph.graph_distances(PM, None, points, edge=10.5)
    goal = jnp.asarray([[2.0, 2.0]])
    obs = jnp.asarray([[0.0, 2.0]])  # the left top; the straight line to the goal is 20 steps, the way round 60
    to_goal = waypoint_graph.distance_to_goals(PM, None, points, paths, goal, edge=10.5)
    target, dist, route = choice.choose(
        PM, None, obs, goal, points, reach=12.0, to_goal=to_goal, graph=paths, edge=10.5
    )
    np.testing.assert_allclose(route[0], 60.0, rtol=1e-3)  # the goal's own distance: the way round
    # Beyond one hop, the graph's 60 steps (not the critic's 20) decide that the goal is far; the reachable
    # waypoints are the left top itself (0 steps, 60 to go) and [0, 1] (10 steps, 50 to go): [0, 1] wins.
    np.testing.assert_allclose(target[0], [0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(dist[0], 10.0, rtol=1e-3)
    direct_target, _, direct_route = choice.choose(PM, None, obs, goal, points, reach=12.0)
    np.testing.assert_allclose(direct_route[0], 20.0, rtol=1e-3)
    # Without the graph the critic's straight line ranks the left top itself nearest the goal: no progress.
    np.testing.assert_allclose(direct_target[0], [0.0, 2.0], atol=1e-6)
    # With a longer reach the critic alone would head straight for the goal (20 steps by the line); along the
    # graph only the left side is within 25 steps, and its bottom [0, 0] (40 to go) is the best of it.
    target, dist, _ = choice.choose(PM, None, obs, goal, points, reach=25.0, to_goal=to_goal, graph=paths, edge=10.5)
    np.testing.assert_allclose(target[0], [0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(dist[0], 20.0, rtol=1e-3)
    straight, *_ = choice.choose(PM, None, obs, goal, points, reach=25.0)
    np.testing.assert_allclose(straight[0], goal[0], atol=1e-6)
    # The hierarchy passes the graph through: its coarse plan (10 steps: stride 4 of (1, 4)) ends at that waypoint.
    pc = PlannerConfig(num_candidates=2, top_m=1, refine_steps=0, beta=0.0, waypoint_reach=12, waypoint_edge=10)
    _, coarse, stride, *_ = hierarchical_plan(
        PM,
        {},
        None,
        obs,
        goal,
        jax.random.PRNGKey(0),
        pc=pc,
        sigma=0.0,
        strides=(1, 4),
        waypoints=points,
        to_goal=jnp.asarray(to_goal),
        graph=jnp.asarray(paths),
    )
    assert int(stride[0]) == 4
    np.testing.assert_allclose(coarse.states[0, -1], [0.0, 1.0], atol=1e-6)
