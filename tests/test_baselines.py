"""The baselines on the shared backbone: Diffuser's inpainting, sampler, loss, config and plan verb, and its CLI run."""

import dataclasses
import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mcplanner import configs
from mcplanner.cli.main import main
from mcplanner.errors import UserError
from mcplanner.gctm.model import condition, make_gctm, uniform_stats
from mcplanner.methods import diffuser
from mcplanner.planners.decision import decide
from mcplanner.planners.planner import make_planner
from mcplanner.training.components import init_state, load_trained
from mcplanner.training.update import step_grid, update
from test_training import batch_of


def test_inpaint_sets_only_the_first_and_last_states():
    x = jnp.arange(2 * 3 * 4, dtype=jnp.float32).reshape(2, 3, 4)
    start, goal = jnp.full((2, 2), -1.0), jnp.full((2, 2), -2.0)
    y = np.asarray(diffuser.inpaint(x, start, goal))
    expected = np.asarray(x).copy()
    expected[:, 0, :2], expected[:, -1, :2] = -1.0, -2.0
    np.testing.assert_array_equal(y, expected)


class _ConstantDenoiser:
    """g(x, t, t; c) = a fixed window and a count of calls: the Euler sampler must land on it."""

    goal_input, inpaint_goal = False, True

    def __init__(self, x0):
        self.x0, self.calls = x0, 0

    def denoiser(self, params, cond):
        return lambda x, t: self.g(params, x, t, t, cond)

    def g(self, params, x, t, s, cond):
        self.calls += 1
        return jnp.broadcast_to(self.x0, x.shape)


def test_sampler_lands_on_the_denoisers_window_with_start_and_goal_inpainted():
    x0 = jnp.full((1, 3, 4), 0.5)
    model = _ConstantDenoiser(x0)
    x1 = jnp.asarray(np.random.default_rng(0).normal(size=(2, 3, 4)), jnp.float32)
    start, goal = jnp.zeros((2, 2)), jnp.ones((2, 2))
    out = np.asarray(diffuser.sample(model, None, x1, jnp.zeros((2, 5)), start, goal, steps=7))
    expected = np.full((2, 3, 4), 0.5, np.float32)
    expected[:, 0, :2], expected[:, -1, :2] = 0.0, 1.0
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-6)
    assert model.calls == 1  # traced once inside the scan: one network call per step, 7 steps


def test_method_defaults_then_presets_and_set_override_them():
    cfg = configs.load('cpu', method='diffuser')
    assert cfg.train.method == configs.Method.DIFFUSER and not cfg.model.endpoint_input
    assert cfg.model.prior_sigma == 1.0 and cfg.planner.num_candidates == 1 and cfg.planner.refine_steps == 0
    assert cfg.planner.sample_steps == 256 and cfg.model.width == 32  # the paper's steps, the cpu network
    assert configs.load('tiny', method='diffuser').planner.sample_steps == 4  # tiny.json's "methods" section
    assert configs.load('cpu', {'planner.num_candidates': '8'}, method='diffuser').planner.num_candidates == 8
    assert not configs.load('cpu', {'train.method': 'diffuser'}).model.endpoint_input  # --set chooses it too
    plain = configs.load('cpu')
    assert plain.train.method == configs.Method.MCPLANNER and plain.model.endpoint_input
    with pytest.raises(UserError, match='train.method is one of mcplanner, diffuser, dd, diffuserlite, dv'):
        configs.load('cpu', method='difuser')
    # --planning paper on a Diffuser run keeps the method's own planner choices.
    assert configs.planning_of(cfg, named='paper').planner.num_candidates == 1


@pytest.fixture(scope='module')
def diffuser_setup(tiny_config):
    config = configs.load('tiny', method='diffuser')
    stats = uniform_stats(config.model.strides, 4, var1=1.0, cov01=0.0)
    gctm = make_gctm(config.model, 2, 4, stats)
    state, tx = init_state(config, gctm, 2, 2)
    return config, gctm, state, tx


def test_the_network_never_sees_start_or_goal(diffuser_setup):
    _, gctm, state, _ = diffuser_setup
    # Random weights everywhere (the output layer starts at zero, which would hide what the network reads).
    leaves, tree = jax.tree.flatten(state.params)
    keys = jax.random.split(jax.random.PRNGKey(0), len(leaves))
    params = jax.tree.unflatten(
        tree, [p + 0.3 * jax.random.normal(k, p.shape) for p, k in zip(leaves, keys, strict=True)]
    )
    x = jnp.asarray(np.random.default_rng(0).normal(size=(2, 8, 4)), jnp.float32)
    t = jnp.full((2,), 0.5)
    a = gctm.g(params, x, t, t, condition(jnp.zeros((2, 2)), jnp.zeros((2, 2)), jnp.array([1, 4])))
    b = gctm.g(params, x, t, t, condition(jnp.ones((2, 2)), -jnp.ones((2, 2)), jnp.array([1, 4])))
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    c = gctm.g(params, x, t, t, condition(jnp.zeros((2, 2)), jnp.zeros((2, 2)), jnp.array([4, 1])))
    assert not np.allclose(np.asarray(a), np.asarray(c))  # the stride it is told


def test_diffuser_loss_falls_on_a_batch_it_can_overfit(diffuser_setup):
    config, gctm, _, _ = diffuser_setup
    config = dataclasses.replace(config, train=dataclasses.replace(config.train, lr_base=0.16))
    state, tx = init_state(config, gctm, 2, 2)
    batch, goal_batch = batch_of(config, b=8)
    kw = dict(gctm=gctm, tx=tx, train_config=config.train, critic_config=config.critic, act_dim=2)
    losses = []
    for _ in range(400):
        state, metrics = update(state, batch, goal_batch, step_grid(config.train, 4), **kw)
        losses.append(float(metrics['train/loss']))
    assert set(metrics) >= {'train/loss', 'train/fm_loss'} and 'train/gctm_loss' not in metrics
    # Noisy windows near t = 1 keep part of the loss however well 8 windows are learnt: 9.9 -> 6.6 here.
    assert np.mean(losses[-50:]) < 0.8 * np.mean(losses[:50])


@pytest.mark.slow
def test_diffuser_trains_plans_and_evaluates_through_the_cli(tmp_path, data_dir, monkeypatch, capsys):
    monkeypatch.setenv('OGBENCH_DATA_DIR', data_dir)
    workdir = str(tmp_path / 'diffuser')
    train = ['train', 'pointmaze-medium-navigate-v0', '--config', 'tiny', '--method', 'diffuser']
    assert main([*train, '--workdir', workdir, '--no-progress']) == 0
    saved = json.load(open(os.path.join(workdir, 'config.json')))
    assert saved['train']['method'] == 'diffuser' and saved['planner']['num_candidates'] == 1
    trained = load_trained(workdir)
    planner = make_planner(trained)
    assert planner.model.method == 'diffuser'
    start = jnp.asarray(np.random.default_rng(0).normal(size=(3, 2)), jnp.float32)
    goal = start + 0.5
    d = decide(planner, start, goal, jax.random.PRNGKey(0))
    h = trained.config.model.horizon
    assert d.dense.states.shape == (3, h, 2) and d.dense.actions.shape == (3, h, 2)
    # The dense plan runs from the state to the subgoal exactly: both are inpainted.
    np.testing.assert_array_equal(np.asarray(d.dense.states[:, 0]), np.asarray(start))
    np.testing.assert_array_equal(np.asarray(d.dense.states[:, -1]), np.asarray(d.subgoal))
    evaluate = ['eval', 'pointmaze-medium-navigate-v0', '--checkpoint', workdir, '--episodes', '1', '--tasks', '1']
    assert main([*evaluate, '--no-progress']) == 0
    results = json.load(open(os.path.join(workdir, 'eval', 'results.json')))
    assert results['episodes_per_task'] == 1 and 'task1' in results['per_task_success']
    assert results['method'] == 'diffuser' and results['planner']['method'] == 'diffuser'


def _result(dataset, mean, method=None):
    r = {
        'dataset': dataset,
        'overall_success_mean': mean,
        'overall_success_std': 1.0,
        'per_task_success': {'task1': mean},
        'seeds': [0, 1],
        'episodes_per_task': 50,
    }
    return r if method is None else {**r, 'method': method}


def test_report_keeps_one_row_per_dataset_and_method(tmp_path, capsys):
    runs = tmp_path / 'runs'
    for name, result in {
        'mc': _result('pointmaze-medium-navigate-v0', 90.0),  # written before results named their method
        'diff': _result('pointmaze-medium-navigate-v0', 40.0, 'diffuser'),
    }.items():
        os.makedirs(runs / name)
        (runs / name / 'results.json').write_text(json.dumps(result))
    out = tmp_path / 'results'
    assert main(['report', '--runs', str(runs), '--results-dir', str(out)]) == 0
    table = capsys.readouterr().out
    assert '| Dataset | mcplanner | diffuser |' in table
    assert '| pointmaze-medium-navigate-v0 | 90 ±1 | 40 ±1 |' in table
    assert json.loads((out / 'eval_pointmaze-medium-navigate-v0.json').read_text())['overall_success_mean'] == 90
    diff = json.loads((out / 'eval_pointmaze-medium-navigate-v0_diffuser.json').read_text())
    assert diff['overall_success_mean'] == 40 and diff['method'] == 'diffuser'
