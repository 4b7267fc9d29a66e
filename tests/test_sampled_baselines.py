"""The state-only sampled baselines (DD, DiffuserLite, DV): DD's guided condition, the state-only loss, the
inverse-dynamics model and its pairs, the executed step targets, their configs, and each one's CLI run."""

import dataclasses
import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mcplanner import configs
from mcplanner.cli.main import main
from mcplanner.data.normalizer import Normalizer
from mcplanner.data.sampler import PairSampler
from mcplanner.errors import UserError
from mcplanner.gctm.model import make_gctm, uniform_stats
from mcplanner.methods import diffuser, inverse_dynamics
from mcplanner.planners.closed_loop import step_targets
from mcplanner.planners.decision import decide
from mcplanner.planners.planner import make_planner
from mcplanner.training.components import load_trained
from test_training import batch_of


def test_dd_condition_flags_the_goal_and_nulls_it_where_withheld():
    cond = jnp.asarray([[9.0, 9.0, 1.0, 2.0, 0.4], [9.0, 9.0, 3.0, 4.0, 0.0]])
    out = np.asarray(diffuser.goal_condition(cond, 2, jnp.asarray([True, False])))
    np.testing.assert_array_equal(out, np.float32([[1, 1, 1, 2, 0.4], [0, 0, 0, 0, 0]]))


@dataclasses.dataclass(frozen=True)
class _CondEcho:
    """g returns the network condition's first 4 entries at every keyframe: the guided mix is then exact."""

    obs_dim: int = 2
    goal_input: bool = True

    def g(self, params, x, t, s, cond):
        return jnp.broadcast_to(cond[:, None, :4], x.shape)


@pytest.mark.parametrize('w', [0.0, 1.0, 1.2])
def test_guidance_is_null_plus_w_times_goal_minus_null(w):
    cond = jnp.asarray([[0.0, 0.0, 1.0, -2.0, 0.2]])
    x = jnp.zeros((1, 3, 4))
    out = np.asarray(diffuser.denoiser(_CondEcho(), None, cond, w)(x, jnp.ones(1)))
    # goal-given prediction (1, 1, 1, -2), null prediction 0.
    np.testing.assert_allclose(out, np.broadcast_to(w * np.float32([1, 1, 1, -2]), (1, 3, 4)), rtol=1e-6)


def _model(method, **model):
    config = configs.load('tiny', method=method)
    config = dataclasses.replace(config, model=dataclasses.replace(config.model, **model))
    gctm = make_gctm(config.model, 2, 4, uniform_stats(config.model.strides, 4, var1=1.0, cov01=0.0))
    params = gctm.init(jax.random.PRNGKey(0), config.model.horizon)
    leaves, tree = jax.tree.flatten(params)  # random output layer too: the zero init would hide what it reads
    keys = jax.random.split(jax.random.PRNGKey(1), len(leaves))
    params = jax.tree.unflatten(
        tree, [p + 0.3 * jax.random.normal(k, p.shape) for p, k in zip(leaves, keys, strict=True)]
    )
    return config, gctm, params


def test_a_state_only_loss_ignores_the_action_channels():
    for method, ignores in (('diffuserlite', True), ('diffuser', False)):
        config, gctm, params = _model(method)
        batch, _ = batch_of(config, b=4)
        other = {**batch, 'actions': -batch['actions']}
        a, _ = diffuser.loss(gctm, params, batch, jax.random.PRNGKey(3))
        b, _ = diffuser.loss(gctm, params, other, jax.random.PRNGKey(3))
        assert (float(a) == float(b)) == ignores, method


def test_dd_loss_never_sees_a_goal_it_withholds():
    config, gctm, params = _model('dd')
    batch, _ = batch_of(config, b=4)
    moved = {**batch, 'goal': batch['goal'] + 1.0}  # DD does not inpaint the goal: only its condition reads it
    loss = lambda b, dropout: float(diffuser.loss(gctm, params, b, jax.random.PRNGKey(3), dropout)[0])  # noqa: E731
    assert loss(batch, 1.0) == loss(moved, 1.0)
    assert loss(batch, 0.0) != loss(moved, 0.0)


def test_pair_sampler_draws_gaps_inside_one_episode():
    obs = np.arange(10, dtype=np.float32)[:, None].repeat(2, 1)
    act = -obs
    terminals = np.zeros(10, bool)
    terminals[[3, 9]] = True  # episodes 0..3 and 4..9
    norm = Normalizer(np.zeros(2), np.ones(2), np.zeros(2), np.ones(2))
    batch = PairSampler(obs, act, terminals, norm, max_gap=4).sample(np.random.default_rng(0), 500)
    i, j = batch.obs[:, 0].astype(int), batch.target[:, 0].astype(int)
    np.testing.assert_array_equal(j - i, batch.gap)
    assert batch.gap.min() == 1 and batch.gap.max() == 4
    assert ((i <= 3) == (j <= 3)).all() and not np.isin(i, [3, 9]).any()  # never across an end, never from one
    np.testing.assert_array_equal(batch.action[:, 0], -i)


def test_inverse_dynamics_learns_the_velocity_between_two_states():
    ic = configs.InverseConfig(hidden=(32, 32), lr=3e-3, max_gap=4)
    state = inverse_dynamics.create(jax.random.PRNGKey(0), 2, 2, ic)
    step = jax.jit(lambda s, b: inverse_dynamics.step(s, b, ic))
    rng = np.random.default_rng(0)
    losses = []
    for _ in range(300):
        obs = rng.normal(size=(128, 2)).astype(np.float32)
        gap = rng.integers(1, 5, size=128).astype(np.int32)
        action = rng.uniform(-1, 1, size=(128, 2)).astype(np.float32)
        batch = {'obs': obs, 'target': obs + gap[:, None] * action, 'gap': gap, 'action': action}
        state, metrics = step(state, batch)
        losses.append(float(metrics['inverse/loss']))
    assert np.mean(losses[-20:]) < 0.05 * np.mean(losses[:20])


def test_step_targets_point_at_the_next_keyframe():
    assert [step_targets(k, 1, 8) for k in range(3)] == [(1, 1), (2, 1), (3, 1)]
    assert step_targets(7, 1, 8) == step_targets(9, 1, 8) == (7, 1)  # past the window: its last keyframe
    assert [step_targets(k, 16, 32) for k in (0, 7, 16)] == [(1, 16), (1, 9), (2, 16)]
    # planner.track_ahead: the keyframe at least `ahead` steps on, still the last one past the window's end.
    assert [step_targets(k, 1, 32, ahead=4) for k in (0, 5, 27, 30)] == [(4, 4), (9, 4), (31, 4), (31, 1)]
    assert [step_targets(k, 16, 32, ahead=4) for k in (0, 13, 16)] == [(1, 16), (2, 19), (2, 16)]


def test_track_ahead_and_replan_every_must_be_positive():
    from mcplanner import configs
    from mcplanner.errors import UserError

    assert configs.load('cpu', {'planner.track_ahead': '4'}).planner.track_ahead == 4
    for key in ('planner.track_ahead', 'planner.replan_every'):
        with pytest.raises(UserError, match=f'{key} must be at least 1, got 0'):
            configs.load('cpu', {key: '0'})


def test_the_three_methods_defaults_and_cpu_reductions():
    dd, dl, dv = (configs.load('cpu', method=m) for m in ('dd', 'diffuserlite', 'dv'))
    assert dd.model.goal_input and not dd.model.inpaint_goal and dd.model.state_only
    assert (dd.train.goal_dropout, dd.planner.guidance, dd.planner.sample_steps) == (0.25, 1.2, 200)
    assert dl.model.state_only and dl.model.inpaint_goal and not dl.model.goal_input
    assert (dl.planner.num_candidates, dl.planner.sample_steps, dl.planner.dense_stride) == (64, 3, 1)
    assert (dv.planner.num_candidates, dv.planner.dense_stride, dv.inverse.max_gap) == (50, 16, 16)
    assert dv.planner.sample_steps == 5 and dv.routing.reach == 0  # cpu.json's reduction of DV's 20 steps
    assert {dd.train.steps, dl.train.steps, dv.train.steps} == {44000}  # the equal-wall-time budget
    assert configs.load('paper', method='dv').planner.sample_steps == 20
    # Without routing (--planning paper) a run keeps its method's planner choices as it trained them.
    off = configs.planning_of(dv, named='paper')
    assert (off.planner.sample_steps, off.planner.dense_stride, off.routing.waypoints) == (5, 16, 0)
    assert off.planner.endpoint == configs.load('paper').planner.endpoint  # the rest is the paper's planning


@pytest.mark.slow
@pytest.mark.parametrize('method', ['dd', 'diffuserlite', 'dv'])
def test_state_only_methods_train_plan_and_evaluate_through_the_cli(method, tmp_path, data_dir, monkeypatch):
    monkeypatch.setenv('OGBENCH_DATA_DIR', data_dir)
    workdir = str(tmp_path / method)
    train = ['train', 'pointmaze-medium-navigate-v0', '--config', 'tiny', '--method', method]
    assert main([*train, '--workdir', workdir, '--no-progress']) == 0
    assert os.path.isdir(os.path.join(workdir, 'inverse')) and os.path.isfile(
        os.path.join(workdir, 'inverse_metrics.csv')
    )
    trained = load_trained(workdir)
    planner = make_planner(trained)
    assert planner.model.inverse_net is not None and planner.model.method == method
    start = jnp.asarray(np.random.default_rng(0).normal(size=(3, 2)), jnp.float32)
    d = decide(planner, start, start + 0.5, jax.random.PRNGKey(0))
    h, ds = trained.config.model.horizon, trained.config.planner.dense_stride
    assert d.dense.states.shape == (3, h, 2) and d.dense.actions.shape == (3, h, 2)
    np.testing.assert_array_equal(np.asarray(d.dense.states[:, 0]), np.asarray(start))  # the start is inpainted
    if trained.config.model.inpaint_goal:
        np.testing.assert_array_equal(np.asarray(d.dense.states[:, -1]), np.asarray(d.subgoal))
    # The plan's actions are the inverse model's between its consecutive keyframes, at the dense stride.
    inv = planner.model.inverse_net.apply(
        planner.inverse_params, d.dense.states[:, 0], d.dense.states[:, 1], jnp.full(3, ds, jnp.int32)
    )
    np.testing.assert_allclose(np.asarray(d.dense.actions[:, 0]), np.asarray(inv), rtol=1e-5, atol=1e-6)
    with pytest.raises(UserError, match='planner.dense_stride 2 is not a stride'):
        make_planner(trained, configs.planning_of(trained.config, {'planner.dense_stride': '2'}))
    evaluate = ['eval', 'pointmaze-medium-navigate-v0', '--checkpoint', workdir, '--episodes', '1', '--tasks', '1']
    assert main([*evaluate, '--no-progress']) == 0
    results = json.load(open(os.path.join(workdir, 'eval', 'results.json')))
    assert results['method'] == method and 'task1' in results['per_task_success']
