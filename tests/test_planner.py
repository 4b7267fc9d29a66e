"""Planner contracts: shapes and finiteness, batched == per-candidate loop, refinement lowers terminal error."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mcplanner.control.hierarchy import choose_stride, hierarchical_plan
from mcplanner.errors import UserError
from mcplanner.planners.mcplanner import PlannerModel, final_plan, plan, planner_model, synthesize
from mcplanner.training.components import load_trained


@pytest.fixture(scope='module')
def trained(tiny_run):
    return load_trained(tiny_run)


def test_plan_shapes_and_finite(trained):
    pm = planner_model(trained)
    pc = trained.config.planner
    b, h = 3, trained.config.model.horizon
    start = jnp.asarray(np.random.default_rng(0).normal(size=(b, 2)), jnp.float32)
    goal = start + 1.0
    p = plan(
        pm,
        trained.params,
        trained.critic_params,
        start,
        goal,
        jnp.array([1, 4, 4]),
        jax.random.PRNGKey(0),
        pc=pc,
        sigma=0.05,
    )
    assert p.states.shape == (b, h, 2) and p.actions.shape == (b, h, 2)
    assert p.coarse_states.shape == (b, len(pc.coarse_times), h, 2)
    assert p.candidate_scores.shape == (b, pc.num_candidates)
    for leaf in jax.tree.leaves(p):
        assert np.isfinite(np.asarray(leaf)).all()
    np.testing.assert_allclose(p.score, p.candidate_scores.min(1), rtol=1e-6)
    dense, coarse, stride, subgoal, _ = hierarchical_plan(
        pm, trained.params, trained.critic_params, start, goal, jax.random.PRNGKey(1), pc=pc, sigma=0.05, strides=(1, 4)
    )
    assert dense.states.shape == (b, h, 2) and subgoal.shape == (b, 2) and stride.shape == (b,)
    assert set(np.asarray(stride).tolist()) <= {1, 4}


def test_batched_synthesis_equals_per_candidate_loop(trained):
    pm = planner_model(trained)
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


@dataclasses.dataclass(frozen=True)
class ToyGCTM:
    """G(x, t, s) = x + (t - s) * A x-independent drift toward zero actions: a smooth, eps-dependent toy map."""

    def G(self, params, x, t, s, cond):
        w = params['w']
        return x + ((t - s)[:, None, None]) * jnp.tanh(w * x)


@pytest.mark.parametrize('endpoint', ['chain', 'jump'])
def test_refinement_lowers_terminal_error(endpoint):
    pm = PlannerModel(gctm=ToyGCTM(), critic_net=None, obs_dim=2, act_dim=1, horizon=6, discount=0.99)
    from mcplanner.configs import PlannerConfig

    base = PlannerConfig(num_candidates=8, top_m=8, refine_steps=0, refine_lr=0.1, beta=0.0, endpoint=endpoint)
    start = jnp.zeros((4, 2))
    goal = jnp.asarray(np.random.default_rng(0).normal(size=(4, 2)), jnp.float32)
    params = {'w': jnp.float32(0.8)}
    stride = jnp.ones(4, jnp.int32)
    key = jax.random.PRNGKey(3)
    p0 = plan(pm, params, None, start, goal, stride, key, pc=base, sigma=0.3)
    p2 = plan(pm, params, None, start, goal, stride, key, pc=dataclasses.replace(base, refine_steps=2), sigma=0.3)
    assert (np.asarray(p2.terminal_error) < np.asarray(p0.terminal_error)).all()
    # A huge step makes the refined candidates worse: they are rejected, so the result is never worse.
    p_big = plan(
        pm,
        params,
        None,
        start,
        goal,
        stride,
        key,
        pc=dataclasses.replace(base, refine_steps=2, refine_lr=50.0),
        sigma=0.3,
    )
    assert (np.asarray(p_big.terminal_error) <= np.asarray(p0.terminal_error) + 1e-6).all()


def test_choose_stride():
    d = jnp.array([0.0, 31.0, 32.0, 100.0, 500.0, 10_000.0])
    np.testing.assert_array_equal(choose_stride(d, (1, 4, 16), 32), [1, 1, 4, 4, 16, 16])


@dataclasses.dataclass(frozen=True)
class EuclidCritic:
    """V(s, g) = -||s - g||: a critic whose value through a keyframe is known in closed form."""

    def apply(self, params, s, g):
        return -jnp.linalg.norm(s - g, axis=-1)


def test_value_through_keyframe_scores_the_subgoal():
    from mcplanner.configs import PlannerConfig
    from mcplanner.planners.mcplanner import critic_via_keyframe

    pm = PlannerModel(gctm=ToyGCTM(), critic_net=EuclidCritic(), obs_dim=2, act_dim=1, horizon=6, discount=0.99)
    states = jnp.asarray(np.random.default_rng(1).normal(size=(3, 6, 2)), jnp.float32)
    start, goal, j = jnp.zeros((3, 2)), jnp.ones((3, 2)), jnp.array([0, 2, 5])
    v = critic_via_keyframe(pm, None, states, start, goal, j)
    key = np.asarray(states)[np.arange(3), np.asarray(j)]
    expect = -np.linalg.norm(key, axis=-1) - np.linalg.norm(key - 1.0, axis=-1)
    np.testing.assert_allclose(v, expect, rtol=1e-5)
    # In the planner, the winner is the candidate with the best (terminal error - beta * that value).
    pc = PlannerConfig(num_candidates=8, top_m=2, refine_steps=1, beta=10.0)
    p = plan(
        pm,
        {'w': jnp.float32(0.8)},
        None,
        start,
        goal,
        jnp.ones(3, jnp.int32),
        jax.random.PRNGKey(0),
        pc=pc,
        sigma=0.5,
        value_at=jnp.array([2, 2, 2]),
    )
    via = critic_via_keyframe(pm, None, p.states, start, goal, jnp.array([2, 2, 2]))
    np.testing.assert_allclose(p.value, via, rtol=1e-5)
    np.testing.assert_allclose(p.score, p.terminal_error - 10.0 * via, rtol=1e-5)
    np.testing.assert_allclose(p.score, p.candidate_scores.min(1), rtol=1e-6)


@pytest.mark.parametrize('endpoint', ['chain', 'jump'])
def test_warm_start_latent_is_candidate_zero(endpoint):
    from mcplanner.configs import PlannerConfig
    from mcplanner.gctm.model import condition
    from mcplanner.gctm.prior import linear_prior

    pm = PlannerModel(gctm=ToyGCTM(), critic_net=None, obs_dim=2, act_dim=1, horizon=6, discount=0.99)
    params = {'w': jnp.float32(0.8)}
    start, goal = jnp.zeros((2, 2)), jnp.ones((2, 2))
    stride = jnp.ones(2, jnp.int32)
    warm = jnp.asarray(np.random.default_rng(2).normal(size=(2, 6, 3)), jnp.float32)
    one = PlannerConfig(num_candidates=1, top_m=1, refine_steps=0, beta=0.0, endpoint=endpoint)
    p = plan(pm, params, None, start, goal, stride, jax.random.PRNGKey(0), pc=one, sigma=0.3, warm=warm)
    np.testing.assert_allclose(p.eps, warm)
    x1 = linear_prior(start, goal, 6, 1) + warm
    expect = final_plan(pm, params, x1, condition(start, goal, stride), jnp.asarray(one.coarse_times), endpoint)
    np.testing.assert_allclose(p.states, expect[..., :2], rtol=1e-5, atol=1e-6)
    # With more candidates, the returned latent is the winner's: candidate 0 wins where its score is lowest.
    many = dataclasses.replace(one, num_candidates=6)
    q = plan(pm, params, None, start, goal, stride, jax.random.PRNGKey(0), pc=many, sigma=0.3, warm=p.eps)
    assert (np.asarray(q.score) <= np.asarray(p.score) + 1e-6).all()


def test_jump_endpoint_is_the_one_call_plan():
    pm = PlannerModel(gctm=ToyGCTM(), critic_net=None, obs_dim=2, act_dim=1, horizon=6, discount=0.99)
    params = {'w': jnp.float32(0.8)}
    x1 = jnp.asarray(np.random.default_rng(4).normal(size=(2, 6, 3)), jnp.float32)
    cond = jnp.zeros((2, 5))
    coarse = jnp.asarray((0.8, 0.6, 0.4, 0.2, 0.0))
    jump = final_plan(pm, params, x1, cond, coarse, 'jump')
    np.testing.assert_allclose(jump, ToyGCTM().G(params, x1, jnp.ones(2), jnp.zeros(2), cond), rtol=1e-6)
    # The toy map is not consistent, so the chain's endpoint differs: the switch really changes what is scored.
    chain = final_plan(pm, params, x1, cond, coarse, 'chain')
    assert np.abs(np.asarray(chain) - np.asarray(jump)).max() > 1e-2


def test_unknown_endpoint_is_refused():
    from mcplanner import configs
    from mcplanner.errors import UserError

    with pytest.raises(UserError, match='planner.endpoint is one of chain, jump'):
        configs.load('cpu', {'planner.endpoint': 'direct'})
    with pytest.raises(UserError, match='planner.waypoint_draw is one of random, cover'):
        configs.load('cpu', {'planner.waypoint_draw': 'grid'})


def test_progress_scores_the_value_where_the_executed_part_ends():
    from mcplanner.configs import PlannerConfig
    from mcplanner.planners.mcplanner import critic_feasibility

    pm = PlannerModel(gctm=ToyGCTM(), critic_net=EuclidCritic(), obs_dim=2, act_dim=1, horizon=6, discount=0.99)
    params = {'w': jnp.float32(0.8)}
    start, goal = jnp.zeros((3, 2)), jnp.ones((3, 2))
    pc = PlannerConfig(num_candidates=8, top_m=2, refine_steps=1, beta=10.0, replan_every=2)
    args = (pm, params, None, start, goal, jnp.ones(3, jnp.int32), jax.random.PRNGKey(0))
    p = plan(*args, pc=pc, sigma=0.5, progress_at=2)
    expect = critic_feasibility(pm, None, p.states) - np.linalg.norm(np.asarray(p.states)[:, 2] - 1.0, axis=-1)
    np.testing.assert_allclose(p.value, expect, rtol=1e-5)
    np.testing.assert_allclose(p.score, p.terminal_error - 10.0 * expect, rtol=1e-5)
    np.testing.assert_allclose(p.score, p.candidate_scores.min(1), rtol=1e-6)
    hops = plan(*args, pc=pc, sigma=0.5)
    np.testing.assert_allclose(hops.value, critic_feasibility(pm, None, hops.states), rtol=1e-5)
    # planner.dense_value=progress hands the dense level keyframe replan_every (2 here) to score at.
    dense, *_ = hierarchical_plan(
        pm,
        params,
        None,
        start,
        goal,
        jax.random.PRNGKey(1),
        pc=dataclasses.replace(pc, dense_value='progress'),
        sigma=0.5,
        strides=(1,),
    )
    at2 = critic_feasibility(pm, None, dense.states) - np.linalg.norm(np.asarray(dense.states)[:, 2] - 1.0, axis=-1)
    np.testing.assert_allclose(dense.value, at2, rtol=1e-5)


def test_a_run_plans_with_its_named_configs_current_planner():
    from mcplanner import configs

    old = dataclasses.replace(
        configs.load('cpu'), planner=dataclasses.replace(configs.load('cpu').planner, waypoint_draw='random')
    )  # as a run saved before the cpu planner took the cover
    pc = configs.planner_of(old, {'planner.waypoints': 4096})
    assert pc.waypoint_draw == 'cover' and pc.avoid_jumps and pc.waypoints == 4096
    custom = dataclasses.replace(old, name='mine')  # not a named config: the run's own planner
    assert configs.planner_of(custom).waypoint_draw == 'random'
    assert configs.planner_of(custom, {'planner.waypoints': 8}).waypoints == 8
    with pytest.raises(UserError, match='not model.width, train.steps'):  # fixed by the checkpoint
        configs.planner_of(old, {'train.steps': 1, 'planner.waypoints': 8, 'model.width': 4})
