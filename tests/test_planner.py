"""Planner contracts: shapes and finiteness, batched == per-candidate loop, refinement lowers terminal error."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from kit import EuclidCritic, ToyGCTM, make, toy_model
from mcplanner import configs
from mcplanner.configs import PlannerConfig
from mcplanner.errors import UserError
from mcplanner.planners.decision import choose_stride, decide
from mcplanner.planners.mcplanner import critic_feasibility, final_plan, plan, synthesize
from mcplanner.planners.planner import make_planner
from mcplanner.training.components import load_trained


@pytest.fixture(scope='module')
def trained(tiny_run):
    return load_trained(tiny_run)


def test_plan_shapes_and_finite(trained):
    planner = make_planner(trained)
    pc = trained.config.planner
    b, h = 3, trained.config.model.horizon
    start = jnp.asarray(np.random.default_rng(0).normal(size=(b, 2)), jnp.float32)
    goal = start + 1.0
    p = plan(planner, start, goal, jnp.array([1, 4, 4]), jax.random.PRNGKey(0))
    assert p.states.shape == (b, h, 2) and p.actions.shape == (b, h, 2)
    assert p.coarse_states.shape == (b, len(pc.coarse_times), h, 2)
    assert p.candidate_scores.shape == (b, pc.num_candidates)
    for leaf in jax.tree.leaves(p):
        assert np.isfinite(np.asarray(leaf)).all()
    np.testing.assert_allclose(p.score, p.candidate_scores.min(1), rtol=1e-6)
    d = decide(planner, start, goal, jax.random.PRNGKey(1))
    assert d.dense.states.shape == (b, h, 2) and d.subgoal.shape == (b, 2) and d.stride.shape == (b,)
    assert set(np.asarray(d.stride).tolist()) <= {1, 4}
    assert np.asarray(d.route_found).all()  # without routing the route is the critic's direct estimate


def test_batched_synthesis_equals_per_candidate_loop(trained):
    pm = make_planner(trained).model
    pc = trained.config.planner
    h, d = trained.config.model.horizon, 4
    rng = np.random.default_rng(0)
    x1 = jnp.asarray(rng.normal(size=(5, h, d)), jnp.float32)
    cond = jnp.asarray(rng.normal(size=(5, 5)), jnp.float32)
    coarse = jnp.asarray(pc.coarse_times, jnp.float32)
    batched, batched_coarse = synthesize(pm, trained.params, x1, cond, coarse, pc.fine_per_interval)
    for i in range(5):
        one, one_coarse = synthesize(pm, trained.params, x1[i : i + 1], cond[i : i + 1], coarse, pc.fine_per_interval)
        np.testing.assert_allclose(batched[i], one[0], rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(batched_coarse[i], one_coarse[0], rtol=1e-4, atol=1e-5)
        # Each coarse state is a direct query G(x1, 1, t_k) (Eq. 16).
        for k, t in enumerate(pc.coarse_times):
            direct = pm.gctm.G(trained.params, x1[i : i + 1], jnp.ones(1), jnp.full((1,), t), cond[i : i + 1])
            np.testing.assert_allclose(batched_coarse[i, k], direct[0], rtol=1e-4, atol=1e-5)
    # The plan is the chain's endpoint at t = 0, the same function that refinement differentiates.
    np.testing.assert_allclose(batched, final_plan(pm, trained.params, x1, cond, coarse), rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize('endpoint', list(configs.Endpoint))
def test_refinement_lowers_terminal_error(endpoint):
    base = PlannerConfig(num_candidates=8, top_m=8, refine_steps=0, refine_lr=0.1, beta=0.0, endpoint=endpoint)
    start = jnp.zeros((4, 2))
    goal = jnp.asarray(np.random.default_rng(0).normal(size=(4, 2)), jnp.float32)
    params = {'w': jnp.float32(0.8)}
    stride = jnp.ones(4, jnp.int32)
    key = jax.random.PRNGKey(3)

    def run(pc):
        return plan(make(toy_model(), params, pc=pc), start, goal, stride, key)

    p0, p2 = run(base), run(dataclasses.replace(base, refine_steps=2))
    assert (np.asarray(p2.terminal_error) < np.asarray(p0.terminal_error)).all()
    # A huge step makes the refined candidates worse: they are rejected, so the result is never worse.
    p_big = run(dataclasses.replace(base, refine_steps=2, refine_lr=50.0))
    assert (np.asarray(p_big.terminal_error) <= np.asarray(p0.terminal_error) + 1e-6).all()


def test_choose_stride():
    d = jnp.array([0.0, 31.0, 32.0, 100.0, 500.0, 10_000.0])
    np.testing.assert_array_equal(choose_stride(d, (1, 4, 16), 32), [1, 1, 4, 4, 16, 16])


def test_score_is_terminal_error_minus_beta_times_the_keyframes_feasibility():
    pm = toy_model(EuclidCritic())
    pc = PlannerConfig(num_candidates=8, top_m=2, refine_steps=1, beta=10.0)
    start, goal = jnp.zeros((3, 2)), jnp.ones((3, 2))
    p = plan(
        make(pm, {'w': jnp.float32(0.8)}, pc=pc, sigma=0.5), start, goal, jnp.ones(3, jnp.int32), jax.random.PRNGKey(0)
    )
    states = np.asarray(p.states)
    hops = -np.linalg.norm(states[:, 1:] - states[:, :-1], axis=-1).mean(-1)  # mean V(tau_j, tau_{j+1})
    np.testing.assert_allclose(p.value, hops, rtol=1e-5)
    np.testing.assert_allclose(p.terminal_error, np.sum((states[:, -1] - 1.0) ** 2, -1), rtol=1e-5)
    np.testing.assert_allclose(p.score, p.terminal_error - 10.0 * hops, rtol=1e-5)
    np.testing.assert_allclose(p.score, p.candidate_scores.min(1), rtol=1e-6)


@pytest.mark.parametrize('endpoint', list(configs.Endpoint))
def test_warm_start_latent_is_candidate_zero(endpoint):
    from mcplanner.gctm.model import condition
    from mcplanner.gctm.prior import linear_prior

    pm, params = toy_model(), {'w': jnp.float32(0.8)}
    start, goal = jnp.zeros((2, 2)), jnp.ones((2, 2))
    stride = jnp.ones(2, jnp.int32)
    warm = jnp.asarray(np.random.default_rng(2).normal(size=(2, 6, 3)), jnp.float32)
    one = PlannerConfig(num_candidates=1, top_m=1, refine_steps=0, beta=0.0, endpoint=endpoint)
    p = plan(make(pm, params, pc=one), start, goal, stride, jax.random.PRNGKey(0), warm=warm)
    np.testing.assert_allclose(p.eps, warm)
    x1 = linear_prior(start, goal, 6, 1) + warm
    expect = final_plan(pm, params, x1, condition(start, goal, stride), jnp.asarray(one.coarse_times), endpoint)
    np.testing.assert_allclose(p.states, expect[..., :2], rtol=1e-5, atol=1e-6)
    # With more candidates, the returned latent is the winner's: candidate 0 wins where its score is lowest.
    many = make(pm, params, pc=dataclasses.replace(one, num_candidates=6))
    q = plan(many, start, goal, stride, jax.random.PRNGKey(0), warm=p.eps)
    assert (np.asarray(q.score) <= np.asarray(p.score) + 1e-6).all()


def test_jump_endpoint_is_the_one_call_plan():
    pm, params = toy_model(), {'w': jnp.float32(0.8)}
    x1 = jnp.asarray(np.random.default_rng(4).normal(size=(2, 6, 3)), jnp.float32)
    cond = jnp.zeros((2, 5))
    coarse = jnp.asarray((0.8, 0.6, 0.4, 0.2, 0.0))
    jump = final_plan(pm, params, x1, cond, coarse, 'jump')
    np.testing.assert_allclose(jump, ToyGCTM().G(params, x1, jnp.ones(2), jnp.zeros(2), cond), rtol=1e-6)
    # The toy map is not consistent, so the chain's endpoint differs: the switch really changes what is scored.
    chain = final_plan(pm, params, x1, cond, coarse, 'chain')
    assert np.abs(np.asarray(chain) - np.asarray(jump)).max() > 1e-2


def test_unknown_choices_are_refused_with_the_valid_ones():
    with pytest.raises(UserError, match='planner.endpoint is one of chain, jump'):
        configs.load('cpu', {'planner.endpoint': 'direct'})
    with pytest.raises(UserError, match='routing.draw is one of random, cover'):
        configs.load('cpu', {'routing.draw': 'grid'})
    with pytest.raises(UserError, match='planner.dense_value is one of hops, progress'):
        configs.load('cpu', {'planner.dense_value': 'subgoal'})


def test_progress_scores_the_value_where_the_executed_part_ends():
    pm, params = toy_model(EuclidCritic()), {'w': jnp.float32(0.8)}
    start, goal = jnp.zeros((3, 2)), jnp.ones((3, 2))
    pc = PlannerConfig(num_candidates=8, top_m=2, refine_steps=1, beta=10.0, replan_every=2)
    planner = make(pm, params, pc=pc, sigma=0.5)
    args = (start, goal, jnp.ones(3, jnp.int32), jax.random.PRNGKey(0))
    p = plan(planner, *args, progress_at=2)
    expect = critic_feasibility(pm, None, p.states) - np.linalg.norm(np.asarray(p.states)[:, 2] - 1.0, axis=-1)
    np.testing.assert_allclose(p.value, expect, rtol=1e-5)
    np.testing.assert_allclose(p.score, p.terminal_error - 10.0 * expect, rtol=1e-5)
    np.testing.assert_allclose(p.score, p.candidate_scores.min(1), rtol=1e-6)
    hops = plan(planner, *args)
    np.testing.assert_allclose(hops.value, critic_feasibility(pm, None, hops.states), rtol=1e-5)
    # planner.dense_value=progress hands the dense level keyframe replan_every (2 here) to score at.
    progress = planner.replace(config=dataclasses.replace(pc, dense_value='progress'))
    dense = decide(progress, start, goal, jax.random.PRNGKey(1)).dense
    at2 = critic_feasibility(pm, None, dense.states) - np.linalg.norm(np.asarray(dense.states)[:, 2] - 1.0, axis=-1)
    np.testing.assert_allclose(dense.value, at2, rtol=1e-5)


def test_a_run_plans_with_its_own_saved_planner_and_routing():
    saved = configs.load('cpu', {'routing.draw': 'random', 'planner.action_gain': 1.3})
    config = configs.planning_of(saved, {'routing.waypoints': 4096})
    assert config.routing.draw == 'random' and config.planner.action_gain == 1.3  # the run's own, not cpu.json's
    assert config.routing.waypoints == 4096 and config.train == saved.train
    with pytest.raises(UserError, match='not model.width, train.steps'):  # fixed by the checkpoint
        configs.planning_of(saved, {'train.steps': 1, 'routing.waypoints': 8, 'model.width': 4})


def test_a_run_can_plan_as_published_with_the_paper_planner():
    saved = configs.load('cpu', dataset='pointmaze-giant-navigate-v0')
    config = configs.planning_of(saved, {'planner.num_candidates': 4}, 'paper')
    assert config.routing == configs.RoutingConfig()  # no routing: Alg. 2 alone
    assert config.planner.endpoint == 'chain' and config.planner.dense_value == 'hops'
    assert config.planner.num_candidates == 4 and config.train == saved.train and config.model == saved.model


def test_a_named_configs_planning_carries_its_presets_for_the_runs_dataset():
    saved = configs.load('cpu', {'routing.waypoints': 8}, dataset='pointmaze-giant-navigate-v0')
    assert configs.planning_of(saved, named='cpu', dataset='pointmaze-giant-navigate-v0').routing.waypoints == 4096
    assert configs.planning_of(saved, named='cpu').routing.waypoints == 1024  # no dataset: no preset


def test_presets_give_each_maze_its_waypoints_and_set_overrides_them():
    assert configs.load('cpu', dataset='pointmaze-medium-navigate-v0').routing.waypoints == 1024
    assert configs.load('cpu', dataset='pointmaze-large-stitch-v0').routing.waypoints == 2048
    assert configs.load('cpu', dataset='pointmaze-teleport-navigate-v0').routing.waypoints == 2048
    assert configs.load('cpu', dataset='pointmaze-giant-navigate-v0').routing.waypoints == 4096
    assert configs.load('cpu', {'routing.waypoints': 8}, dataset='pointmaze-giant-navigate-v0').routing.waypoints == 8
    assert configs.load('paper', dataset='pointmaze-giant-navigate-v0').routing.waypoints == 0  # Alg. 2 as published


def test_the_ant_trains_with_the_ode_anchor_and_the_point_without():
    ant = configs.load('cpu', dataset='antmaze-giant-stitch-v0')
    assert ant.train.lambda_ode == 1.0 and ant.routing.waypoints == 4096
    # The ant walks toward the plan's state 24 steps on through an inverse model of xy offsets up to 32 steps.
    assert (ant.inverse.max_gap, ant.inverse.xy_target, ant.planner.execute) == (32, True, 'inverse')
    assert (ant.planner.track_ahead, ant.routing.edge, ant.inverse.steps) == (24, 16, 100000)
    assert configs.executes_inverse(ant)
    point = configs.load('cpu', dataset='pointmaze-giant-navigate-v0')
    assert (point.planner.execute, point.inverse.xy_target, point.routing.edge) == ('actions', False, 8)
    assert configs.load('cpu', dataset='antmaze-medium-navigate-v0').routing.waypoints == 1024
    assert configs.load('cpu', dataset='pointmaze-medium-navigate-v0').train.lambda_ode == 0.0


def test_configs_saved_with_routing_keys_under_planner_load_into_routing():
    saved = configs.load('cpu').to_dict()
    legacy = {k: v for k, v in saved.items() if k != 'routing'}
    legacy['planner'] = {**saved['planner'], 'waypoints': 2048, 'waypoint_draw': 'cover', 'line_of_sight': True}
    config = configs.from_dict(legacy)
    assert config.routing.waypoints == 2048 and config.routing.draw == 'cover' and config.routing.line_of_sight
