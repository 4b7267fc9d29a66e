"""Waypoints: the stored sample of training states, and the critic's choice of the coarse level's goal."""

import dataclasses
import os

import jax
import jax.numpy as jnp
import numpy as np

from kit import make
from mcplanner.configs import PlannerConfig, RoutingConfig
from mcplanner.planners.decision import decide
from mcplanner.planners.planner import PlannerModel
from mcplanner.planners.routing import Routing, nodes
from mcplanner.planners.routing import graph as waypoint_graph
from mcplanner.planners.routing import target as choice
from mcplanner.planners.routing.run_files import RunFiles
from mcplanner.training.components import load_trained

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
    target, dist, _ = choice.choose(PM, None, obs, goal, Routing(waypoints=points), 30.0, 0.0)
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
    target, dist, _ = choice.choose(
        PM, None, jnp.zeros((1, 2)), jnp.array([[10.0, 0.0]]), Routing(waypoints=points), 20.0, 0.0
    )
    np.testing.assert_allclose(target[0], [5.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(dist[0], 50.0, rtol=1e-3)


def test_hierarchy_plans_to_the_waypoint():
    pc = PlannerConfig(num_candidates=2, top_m=1, refine_steps=0, beta=0.0)
    obs = jnp.zeros((2, 2))
    goal = jnp.array([[6.0, 0.0], [0.5, 0.0]])  # 60 steps (beyond reach) and 5 steps
    points = jnp.array([[0.2, 0.0], [9.0, 9.0]])  # 2 steps away: within one dense window of H - 1 = 7
    plain = make(PM, {}, pc=pc, strides=(1, 4), sigma=0.0)
    routed = plain.replace(routing=Routing(waypoints=points), routing_config=RoutingConfig(waypoints=2, reach=30))
    d = decide(routed, obs, goal, jax.random.PRNGKey(0))
    np.testing.assert_allclose(d.subgoal, [[0.2, 0.0], [0.5, 0.0]], atol=1e-6)
    # The dense plan is the line from the state to that subgoal (StillGCTM, sigma 0).
    np.testing.assert_allclose(d.dense.states[:, -1], d.subgoal, atol=1e-6)
    without = decide(plain, obs, goal, jax.random.PRNGKey(0)).dense
    assert float(jnp.abs(without.states[0, -1] - jnp.array([0.2, 0.0])).max()) > 0.1


def test_a_coarse_plan_no_row_needs_is_not_computed_and_its_latent_carries_over():
    from mcplanner.planners.mcplanner import plan

    pc = PlannerConfig(num_candidates=3, top_m=1, refine_steps=0, beta=0.0, warm_start=True)
    obs = jnp.zeros((2, 2))
    goal = jnp.array([[0.3, 0.0], [0.0, 0.5]])  # 3 and 5 steps: both within one dense window (H - 1 = 7)
    planner = make(PM, {}, pc=pc, strides=(1, 4), sigma=0.1)
    warm = jnp.asarray(np.random.default_rng(0).normal(size=(2, 8, 3)), jnp.float32)
    d = decide(planner, obs, goal, jax.random.PRNGKey(0), warm=(warm, warm))
    assert not np.asarray(d.coarse_used).any()
    np.testing.assert_array_equal(d.coarse.eps, warm)  # the next coarse plan starts from the same latent
    np.testing.assert_array_equal(d.coarse.states, 0.0)
    np.testing.assert_allclose(d.subgoal, goal)
    # The dense plan is what planning to the goal at stride 1 gives, with the decision's own key.
    _, k_dense = jax.random.split(jax.random.PRNGKey(0))
    direct = plan(planner, obs, goal, jnp.ones(2, jnp.int32), k_dense, warm=warm, with_hierarchy=False)
    np.testing.assert_allclose(d.dense.states, direct.states, rtol=1e-6)
    # One far row is enough for the whole batch's coarse plan to be computed.
    far = goal.at[0].set(jnp.array([3.0, 0.0]))  # 30 steps
    d = decide(planner, obs, far, jax.random.PRNGKey(0), warm=(warm, warm))
    np.testing.assert_array_equal(d.coarse_used, [True, False])
    assert np.abs(np.asarray(d.coarse.states[0])).max() > 0.0


def test_draw_is_distinct_rows_and_repeatable():
    obs = np.arange(200, dtype=np.float32).reshape(100, 2)
    drawn = nodes.draw(obs, 30, seed=1)
    assert drawn.shape == (30, 2) and len({tuple(r) for r in drawn}) == 30
    assert {tuple(r) for r in drawn} <= {tuple(r) for r in obs}
    np.testing.assert_array_equal(drawn, nodes.draw(obs, 30, seed=1))


def test_run_files_draw_waypoints_once_per_draw_from_the_training_file(tiny_run, data_dir):
    from mcplanner.data import files

    run = RunFiles(load_trained(tiny_run))
    random, covered = run.waypoints(16, 'random'), run.waypoints(16, 'cover')
    train, _ = files.load_pair('pointmaze-medium-navigate-v0', data_dir)
    np.testing.assert_array_equal(random, nodes.draw(train['observations'], nodes.COUNT, seed=0)[:16])
    np.testing.assert_array_equal(covered, nodes.cover(train['observations'], nodes.COUNT, seed=0, dims=2)[:16])
    assert not np.array_equal(random, covered)
    for name in ('waypoints_random.npz', 'waypoints_cover.npz'):
        assert os.path.exists(os.path.join(tiny_run, 'routing', name))
    np.testing.assert_array_equal(run.waypoints(64, 'cover')[:16], covered)  # prefixes of one stored draw
    # The cover's nearest-neighbour gaps are even: its largest is at most a few times its median.
    from scipy.spatial import cKDTree

    pts = run.waypoints(256, 'cover')
    gap = cKDTree(pts).query(pts, k=2)[0][:, 1]
    assert gap.max() < 3 * np.median(gap)


def test_cover_spreads_over_the_space_where_random_rows_pile_up():
    # 1000 rows at x = 0 (an agent hovering at its goal) and one at each of x = 1..10: farthest-point sampling takes
    # each distinct place once before any repeat; a uniform draw of 11 rows is almost all zeros.
    obs = np.concatenate([np.zeros((1000, 2)), np.stack([np.arange(1, 11), np.zeros(10)], 1)]).astype(np.float32)
    got = nodes.cover(obs, 11, seed=0)
    assert sorted(got[:, 0].tolist()) == list(range(11))
    assert (got[:, 1] == 0).all()
    # Prefixes are farthest-point samples themselves: after the first row, the second is the farthest from it.
    first = got[0, 0]
    assert got[1, 0] == (10.0 if first < 5 else 0.0)
    # `dims` restricts the distance to the leading coordinates (a maze's xy): a third coordinate that varies
    # among the hovering rows is ignored there, so the cover still takes each x once.
    noisy = np.concatenate([obs, np.random.default_rng(0).normal(size=(len(obs), 1)).astype(np.float32)], 1)
    assert sorted(nodes.cover(noisy, 11, seed=0, dims=2)[:, 0].tolist()) == list(range(11))
    assert len(np.unique(nodes.cover(noisy, 11, seed=0)[:, 0])) < 11


def test_graph_distances_go_around_a_gap_without_waypoints():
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
    np.testing.assert_allclose(to_goal[1], choice.NO_ROUTE + direct, rtol=1e-6)


def test_graph_routing_picks_the_waypoint_on_the_way_round():
    points = jnp.asarray([[0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0], [0.0, 2.0]])
    paths = waypoint_graph.graph_distances(PM, None, points, edge=10.5)
    goal = jnp.asarray([[2.0, 2.0]])
    obs = jnp.asarray([[0.0, 2.0]])  # the left top; the straight line to the goal is 20 steps, the way round 60
    to_goal = waypoint_graph.distance_to_goals(PM, None, points, paths, goal, edge=10.5)
    target, dist, route = choice.choose(
        PM, None, obs, goal, Routing(waypoints=points, graph=paths), 12.0, 10.5, to_goal=to_goal
    )
    np.testing.assert_allclose(route[0], 60.0, rtol=1e-3)  # the goal's own distance: the way round
    # Beyond one hop, the graph's 60 steps (not the critic's 20) decide that the goal is far; the reachable
    # waypoints are the left top itself (0 steps, 60 to go) and [0, 1] (10 steps, 50 to go): [0, 1] wins.
    np.testing.assert_allclose(target[0], [0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(dist[0], 10.0, rtol=1e-3)
    direct_target, _, direct_route = choice.choose(PM, None, obs, goal, Routing(waypoints=points), 12.0, 0.0)
    np.testing.assert_allclose(direct_route[0], 20.0, rtol=1e-3)
    # Without the graph the critic's straight line ranks the left top itself nearest the goal: no progress.
    np.testing.assert_allclose(direct_target[0], [0.0, 2.0], atol=1e-6)
    # With a longer reach the critic alone would head straight for the goal (20 steps by the line); along the
    # graph only the left side is within 25 steps, and its bottom [0, 0] (40 to go) is the best of it.
    target, dist, _ = choice.choose(
        PM, None, obs, goal, Routing(waypoints=points, graph=paths), 25.0, 10.5, to_goal=to_goal
    )
    np.testing.assert_allclose(target[0], [0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(dist[0], 20.0, rtol=1e-3)
    straight, *_ = choice.choose(PM, None, obs, goal, Routing(waypoints=points), 25.0, 0.0)
    np.testing.assert_allclose(straight[0], goal[0], atol=1e-6)
    # The hierarchy passes the graph through: its coarse plan (10 steps: stride 4 of (1, 4)) ends at that waypoint.
    pc = PlannerConfig(num_candidates=2, top_m=1, refine_steps=0, beta=0.0)
    rc = RoutingConfig(waypoints=len(points), reach=12, edge=10)
    routing = Routing(waypoints=points, graph=jnp.asarray(paths))
    planner = make(PM, {}, pc=pc, rc=rc, routing=routing, strides=(1, 4), sigma=0.0)
    d = decide(planner, obs, goal, jax.random.PRNGKey(0), to_goal=jnp.asarray(to_goal))
    assert int(d.stride[0]) == 4
    np.testing.assert_allclose(d.coarse.states[0, -1], [0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(d.route[0], 60.0, rtol=1e-3)
    assert bool(d.route_found[0])


def test_a_goal_the_graph_does_not_reach_is_reported_as_no_route():
    # Two waypoints joined, and a goal far from both: no last hop within `edge`, so no path in the graph.
    points = jnp.asarray([[0.0, 0.0], [1.0, 0.0]])
    paths = waypoint_graph.graph_distances(PM, None, points, edge=10.5)
    goal, obs = jnp.asarray([[50.0, 0.0]]), jnp.asarray([[0.5, 0.0]])
    to_goal = waypoint_graph.distance_to_goals(PM, None, points, paths, goal, edge=10.5)
    rc = RoutingConfig(waypoints=2, reach=12, edge=10)
    pc = PlannerConfig(num_candidates=2, top_m=1, refine_steps=0, beta=0.0)
    routing = Routing(waypoints=points, graph=jnp.asarray(paths))
    planner = make(PM, {}, pc=pc, rc=rc, routing=routing, strides=(1, 4), sigma=0.0)
    d = decide(planner, obs, goal, jax.random.PRNGKey(0), to_goal=jnp.asarray(to_goal))
    assert float(d.route[0]) >= choice.NO_ROUTE and not bool(d.route_found[0])
    # The decision then heads for the reachable waypoint the critic puts nearest the goal: [1, 0] (5 steps away,
    # within one dense window, so it is the dense level's subgoal directly).
    np.testing.assert_allclose(d.subgoal[0], [1.0, 0.0], atol=1e-6)
    assert not bool(d.coarse_used[0])


def test_the_waypoint_graph_is_built_once_per_setting_and_critic(tiny_run, monkeypatch):
    import glob

    from mcplanner import configs
    from mcplanner.planners import routing as routing_lib
    from mcplanner.planners.planner import planner_model

    trained = load_trained(tiny_run)
    pm = planner_model(trained)
    rc = RoutingConfig(waypoints=32, edge=6, reach=12)
    first = routing_lib.build(trained, pm, rc)
    files = glob.glob(os.path.join(tiny_run, 'routing', 'graph_*.npz'))
    assert first.graph.shape == (32, 32) and len(files) >= 1

    def no_rebuild(*args, **kwargs):
        raise AssertionError('the graph was built again')

    monkeypatch.setattr(waypoint_graph, 'graph_distances', no_rebuild)
    again = routing_lib.build(trained, pm, rc)
    np.testing.assert_array_equal(again.graph, first.graph)  # read from RUN/routing/graph_KEY.npz
    monkeypatch.undo()
    routing_lib.build(trained, pm, configs.RoutingConfig(waypoints=32, edge=3, reach=12))
    assert len(glob.glob(os.path.join(tiny_run, 'routing', 'graph_*.npz'))) == len(files) + 1  # a new setting


def test_nearest_waypoints_are_the_euclidean_nearest_in_the_whole_state():
    points = jnp.asarray([[0.0, 0.0, 0.0], [1.0, 0.0, 5.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    obs = jnp.asarray([[1.9, 0.0, 0.0], [0.9, 0.0, 4.0]])
    # Dimension 2 counts too: [1, 0, 5] is the second state's nearest.
    np.testing.assert_array_equal(choice.nearest(obs, points, 2), [[2, 0], [1, 0]])


def test_a_hop_pool_that_holds_the_first_hops_chooses_as_the_whole_graph_does():
    # A 8 x 8 grid of waypoints 1 unit (10 steps) apart, hops of one cell. The critic is 10x the Euclidean
    # distance, so a state's 16 nearest waypoints hold every one within a hop: the pool changes no choice.
    grid = np.stack(np.meshgrid(np.arange(8.0), np.arange(8.0)), -1).reshape(-1, 2)
    points = jnp.asarray(grid)
    paths = waypoint_graph.graph_distances(PM, None, points, edge=10.5)
    rng = np.random.default_rng(0)
    obs, goal = jnp.asarray(rng.uniform(0, 7, (32, 2))), jnp.asarray(rng.uniform(0, 7, (32, 2)))
    to_goal = waypoint_graph.distance_to_goals(PM, None, points, paths, goal, edge=10.5)
    routing = Routing(waypoints=points, graph=paths)
    whole = choice.choose(PM, None, obs, goal, routing, 25.0, 10.5, to_goal=to_goal, hop_pool=0)
    for pool in (16, 64, 1000):  # 64 and above: every waypoint, the same computation
        pooled = choice.choose(PM, None, obs, goal, routing, 25.0, 10.5, to_goal=to_goal, hop_pool=pool)
        for a, b in zip(whole, pooled, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-6)
    # A pool of 1: the first hop can only be the nearest waypoint, and some routes then differ.
    one = choice.choose(PM, None, obs, goal, routing, 25.0, 10.5, to_goal=to_goal, hop_pool=1)
    assert not np.allclose(one.route, whole.route)
