"""The jitted update: EMA formula, no gradient into the teacher, exact resume, NaN stop, loss goes down."""

import dataclasses
import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mcplanner import configs, run_folder
from mcplanner.evaluation.report import train_minutes
from mcplanner.gctm.losses import pseudo_huber
from mcplanner.gctm.model import condition, make_gctm, uniform_stats
from mcplanner.gctm.ode import heun_step
from mcplanner.gctm.time_grid import fm_time_grid
from mcplanner.training import loop
from mcplanner.training.components import init_state, load_trained
from mcplanner.training.logger import read_csv
from mcplanner.training.update import gctm_losses, ode_endpoint_loss, step_grid, update


def grid4(config):
    return step_grid(config.train, 4)


def batch_of(config, b=8, obs_dim=2, act_dim=2, seed=0):
    rng = np.random.default_rng(seed)
    h = config.model.horizon
    states = rng.normal(size=(b, h, obs_dim)).astype(np.float32)
    batch = {
        'states': states,
        'actions': rng.uniform(-1, 1, (b, h, act_dim)).astype(np.float32),
        'start': states[:, 0],
        'goal': states[:, -1],
        'stride': np.full(b, 4, np.int32),
    }
    goal_batch = {
        'obs': states[:, 0],
        'next_obs': states[:, 1],
        'goal': states[:, -1],
        'reward': -np.ones(b, np.float32),
        'mask': np.ones(b, np.float32),
        'offset': np.full(b, 5, np.int32),
    }
    return batch, goal_batch


@pytest.fixture(scope='module')
def setup(tiny_config):
    gctm = make_gctm(tiny_config.model, 2, 4, uniform_stats(tiny_config.model.strides, 4))
    state, tx = init_state(tiny_config, gctm, 2, 2)
    return tiny_config, gctm, state, tx


def test_no_gradient_into_ema_teacher(setup):
    config, gctm, state, _ = setup
    batch, _ = batch_of(config)
    # Perturb the EMA params so that the teacher differs from the student, then differentiate w.r.t. the EMA.
    ema = jax.tree.map(lambda p: p + 0.01, state.params)
    grads = jax.grad(
        lambda e: gctm_losses(gctm, config.train, 2, state.params, e, batch, jax.random.PRNGKey(0), grid4(config))[0]
    )(ema)
    assert all(float(jnp.abs(g).max()) == 0.0 for g in jax.tree.leaves(grads))


def test_all_loss_terms_present_and_finite(setup):
    config, gctm, state, _ = setup
    batch, _ = batch_of(config)
    total, terms = gctm_losses(
        gctm, config.train, 2, state.params, state.ema_params, batch, jax.random.PRNGKey(1), grid4(config)
    )
    for k in ('gctm_loss', 'fm_loss', 'ms_loss', 'ctrl_loss', 'loss'):
        assert np.isfinite(float(terms[k]))
    tc = config.train
    expected = (
        terms['gctm_loss']
        + tc.lambda_fm * terms['fm_loss']
        + tc.lambda_ms * terms['ms_loss']
        + tc.lambda_ctrl * terms['ctrl_loss']
    )
    assert float(total) == pytest.approx(float(expected), rel=1e-6)


def test_ablation_switches_drop_terms(setup):
    config, gctm, state, _ = setup
    tc = dataclasses.replace(config.train, use_ms=False, use_ctrl=False, ot=False)
    batch, _ = batch_of(config)
    total, terms = gctm_losses(gctm, tc, 2, state.params, state.ema_params, batch, jax.random.PRNGKey(1), grid4(config))
    assert 'ms_loss' not in terms and 'ctrl_loss' not in terms
    assert float(total) == pytest.approx(float(terms['gctm_loss'] + tc.lambda_fm * terms['fm_loss']), rel=1e-6)


def test_consistency_target_is_the_online_or_the_ema_copy(setup):
    config, gctm, state, _ = setup
    batch, _ = batch_of(config)
    ema = jax.tree.map(lambda p: p + 0.01, state.params)
    loss = {}
    for target in configs.ConsistencyTarget:
        tc = dataclasses.replace(config.train, target=target)
        for name, teacher in (('same', state.params), ('moved', ema)):
            terms = gctm_losses(gctm, tc, 2, state.params, teacher, batch, jax.random.PRNGKey(3), grid4(config))[1]
            loss[target, name] = float(terms['gctm_loss'])
    # With EMA = params both read the same target; moving the EMA moves the EMA target further than the online
    # one (which only sees the EMA through the teacher's ODE step to u).
    assert loss['ema', 'same'] == pytest.approx(loss['online', 'same'], rel=1e-6)
    assert loss['ema', 'moved'] != pytest.approx(loss['online', 'moved'], rel=1e-3)


def test_ode_endpoint_term_is_the_jump_against_a_full_heun_solve(setup):
    config, gctm, state, _ = setup
    tc = dataclasses.replace(config.train, lambda_ode=0.5, ode_steps=3, ode_subbatch=2)
    batch, _ = batch_of(config)
    total, terms = gctm_losses(gctm, tc, 2, state.params, state.ema_params, batch, jax.random.PRNGKey(1), grid4(config))
    rest = total - tc.lambda_ode * terms['ode_loss']
    plain = gctm_losses(
        gctm, config.train, 2, state.params, state.ema_params, batch, jax.random.PRNGKey(1), grid4(config)
    )[0]
    assert float(rest) == pytest.approx(float(plain), rel=1e-5)
    # The term itself: three Heun steps 1 -> t_2 -> t_1 -> 0 of the EMA denoiser, then the distance to G(x1, 1, 0).
    x1 = jnp.asarray(np.random.default_rng(0).normal(size=(2, config.model.horizon, 4)), jnp.float32)
    cond = condition(jnp.asarray(batch['start'][:2]), jnp.asarray(batch['goal'][:2]), jnp.full(2, 4))
    grid = fm_time_grid(3, tc.sigma_min, tc.sigma_max, tc.rho)
    x = x1
    for t, u in ((grid[3], grid[2]), (grid[2], grid[1]), (grid[1], grid[0])):
        x = heun_step(gctm.denoiser(state.ema_params, cond), x, jnp.full(2, t), jnp.full(2, u))
    jump = gctm.G(state.params, x1, jnp.ones(2), jnp.zeros(2), cond)
    expected = pseudo_huber(jump, x).mean()
    got = ode_endpoint_loss(gctm, tc, state.params, state.ema_params, x1, cond)
    assert float(got) == pytest.approx(float(expected), rel=1e-5) and float(got) > 0


def test_ot_lowers_transport_cost(setup):
    config, gctm, state, _ = setup
    batch, _ = batch_of(config, b=32)
    costs = {}
    for ot in (True, False):
        tc = dataclasses.replace(config.train, ot=ot)
        vals = [
            gctm_losses(gctm, tc, 2, state.params, state.ema_params, batch, jax.random.PRNGKey(i), grid4(config))[1][
                'transport_cost'
            ]
            for i in range(4)
        ]
        costs[ot] = float(np.mean(vals))
    assert costs[True] < costs[False]


def _update(config, gctm, tx, state, batch, goal_batch):
    kw = dict(gctm=gctm, tx=tx, train_config=config.train, critic_config=config.critic, act_dim=2)
    return update(state, batch, goal_batch, grid4(config), **kw)


def test_doubling_n_reuses_the_compiled_update(setup):
    config, gctm, state, tx = setup
    batch, goal_batch = batch_of(config)
    kw = dict(gctm=gctm, tx=tx, train_config=config.train, critic_config=config.critic, act_dim=2)
    state, m4 = update(state, batch, goal_batch, step_grid(config.train, 4), **kw)
    compiled = update._cache_size()
    _, m8 = update(state, batch, goal_batch, step_grid(config.train, 8), **kw)
    assert update._cache_size() == compiled
    assert np.isfinite(float(m8['train/loss'])) and float(m8['train/loss']) != float(m4['train/loss'])


def test_ema_update_formula(setup):
    config, gctm, state, tx = setup
    batch, goal_batch = batch_of(config)
    new, metrics = _update(config, gctm, tx, state, batch, goal_batch)
    a = config.train.ema
    for p_new, e_old, e_new in zip(
        jax.tree.leaves(new.params), jax.tree.leaves(state.ema_params), jax.tree.leaves(new.ema_params), strict=True
    ):
        np.testing.assert_allclose(e_new, a * e_old + (1 - a) * p_new, rtol=1e-6, atol=1e-7)
    assert int(new.step) == 1 and np.isfinite(float(metrics['train/grad_norm']))
    assert 'critic/value_loss' in metrics


@pytest.mark.slow
def test_smoke_training_lowers_the_loss(tmp_path, data_dir, tiny_config):
    """A short run lowers the loss on a fixed batch with fixed randomness (t, eps, pairing): the whole jitted
    update, optimizer included, makes progress on its objective. (On fresh batches the tiny model is at its noise
    floor from the first step: the preconditioning already gives the linear-Gaussian denoiser.)"""
    config = configs.apply_overrides(tiny_config, {'train.lr_base': 0.05})
    gctm = make_gctm(config.model, 2, 4, uniform_stats(config.model.strides, 4, 0.5, 0.0025, 0.0))
    state, tx = init_state(config, gctm, 2, 2)
    batch, goal_batch = batch_of(config, b=8, seed=3)
    key = state.rng
    losses = []
    for _ in range(60):
        state, metrics = _update(config, gctm, tx, state.replace(rng=key), batch, goal_batch)
        losses.append(float(metrics['train/loss']))
    assert np.isfinite(losses).all()
    assert np.mean(losses[-5:]) < 0.5 * np.mean(losses[:5]), losses
    # And the CLI-level loop runs end to end on real (tiny) data.
    run = configs.apply_overrides(tiny_config, {'train.steps': 20, 'train.ckpt_every': 20})
    loop.train(run, 'pointmaze-medium-navigate-v0', str(tmp_path), data_dir, show_progress=False)
    assert [int(r['step']) for r in read_csv(str(tmp_path / 'metrics.csv'))] == [5, 10, 15, 20]


@pytest.mark.slow
def test_resume_continues_exactly(tmp_path, data_dir, tiny_config, tiny_run):
    """20 steps in one go (tiny_run) == 10 steps, stop, resume to 20."""
    workdir = str(tmp_path / 'split')
    loop.train(tiny_config, 'pointmaze-medium-navigate-v0', workdir, data_dir, show_progress=False, stop_after=10)
    with open(os.path.join(workdir, run_folder.CLOCK)) as f:
        first = json.load(f)
    assert first['step'] == 10 and first['minutes'] > 0
    os.remove(os.path.join(workdir, 'train_summary_10.json'))  # as if the first call was killed after its checkpoint
    second = loop.train(
        tiny_config, 'pointmaze-medium-navigate-v0', workdir, data_dir, show_progress=False, resume=True
    )
    with open(os.path.join(workdir, run_folder.CLOCK)) as f:
        clock = json.load(f)
    # The clock carries the killed call's minutes on: the run's minutes exceed the resumed call's.
    assert clock['step'] == 20 and clock['minutes'] > first['minutes']
    assert clock['minutes'] > second['minutes_this_call']
    assert train_minutes(workdir) == round(clock['minutes'], 2)
    whole = read_csv(os.path.join(tiny_run, 'metrics.csv'))
    split = read_csv(os.path.join(workdir, 'metrics.csv'))
    assert [r['step'] for r in whole] == [r['step'] for r in split]
    for a, b in zip(whole, split, strict=True):
        for k in a:
            if k.startswith(('train/', 'val/', 'critic/')):
                if '' in (a[k], b[k]):  # val/* only on val steps
                    assert a[k] == b[k], (a['step'], k)
                    continue
                assert float(a[k]) == pytest.approx(float(b[k]), rel=1e-5, abs=1e-7), (a['step'], k)
    assert any(r.get('val/loss') for r in split), 'validation losses are logged'
    p1, p2 = load_trained(tiny_run).params, load_trained(workdir).params
    for x, y in zip(jax.tree.leaves(p1), jax.tree.leaves(p2), strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-7)


def test_existing_run_needs_resume_flag(data_dir, tiny_config, tiny_run):
    from mcplanner.errors import UserError

    with pytest.raises(UserError, match='--resume'):
        loop.train(tiny_config, 'pointmaze-medium-navigate-v0', tiny_run, data_dir, show_progress=False)


def test_nan_loss_stops_and_keeps_last_good_checkpoint(tmp_path, data_dir, tiny_config, monkeypatch):
    real = loop.update
    calls = []

    def poisoned(state, *a, **k):
        new, metrics = real(state, *a, **k)
        calls.append(1)
        if len(calls) > 12:
            metrics = dict(metrics, **{'train/loss': jnp.nan})
        return new, metrics

    monkeypatch.setattr(loop, 'update', poisoned)
    with pytest.raises(loop.NonFiniteLoss, match='step 10'):
        loop.train(tiny_config, 'pointmaze-medium-navigate-v0', str(tmp_path), data_dir, show_progress=False)
    ckpts = sorted(os.listdir(tmp_path / 'checkpoints'))
    assert ckpts == ['10']


def test_critic_mc_lower_bound():
    from mcplanner.training.critic_update import mc_lower_bound

    v = mc_lower_bound(jnp.array([0, 1, 10, -1]), 0.9)
    np.testing.assert_allclose(v[:3], [0.0, -1.0, -(1 - 0.9**10) / 0.1], rtol=1e-6)
    assert v[3] == -np.inf


@pytest.mark.slow
def test_critic_phase_trains_resumes_exactly_and_is_loaded(tmp_path, data_dir, tiny_config, tiny_run, monkeypatch):
    """critic.steps > 0: the critic trains in its own phase into RUN/critic, not inside the GCTM update; 2 chunks
    in one call equal 1 chunk, stop, resume; load_trained prefers it to the state's (absent) critic."""
    import shutil

    from mcplanner.training import phase

    monkeypatch.setattr(phase, 'CHUNK', 6)
    config = configs.apply_overrides(tiny_config, {'critic.steps': 12, 'critic.batch_size': 32})
    whole = str(tmp_path / 'whole')
    summary = loop.train(config, 'pointmaze-medium-navigate-v0', whole, data_dir, show_progress=False)
    assert summary['critic_steps'] == 12 and 'critic_minutes_this_call' in summary
    rows = read_csv(os.path.join(whole, 'critic_metrics.csv'))
    assert [int(r['step']) for r in rows] == [6, 12]
    assert all(np.isfinite(float(r['critic/value_loss'])) for r in rows)
    assert not any(k.startswith('critic/') for k in read_csv(os.path.join(whole, 'metrics.csv'))[0])
    trained = load_trained(whole)
    assert trained.critic_net is not None

    # --critic-only into a run trained with its critic alongside: half, then resume to the end.
    split = str(tmp_path / 'split')
    shutil.copytree(tiny_run, split)
    half = configs.apply_overrides(config, {'critic.steps': 6})
    loop.train(half, 'pointmaze-medium-navigate-v0', split, data_dir, show_progress=False, critic_only=True)
    loop.train(config, 'pointmaze-medium-navigate-v0', split, data_dir, show_progress=False, critic_only=True)
    again = loop.train(config, 'pointmaze-medium-navigate-v0', split, data_dir, show_progress=False, critic_only=True)
    assert again['critic_minutes_this_call'] == 0.0  # finished: nothing retrained
    resumed = load_trained(split)
    for x, y in zip(jax.tree.leaves(trained.critic_params), jax.tree.leaves(resumed.critic_params), strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-6)
    in_state = jax.tree.leaves(load_trained(tiny_run).critic_params)
    assert any(not np.allclose(a, b) for a, b in zip(in_state, jax.tree.leaves(resumed.critic_params), strict=True))


def test_critic_only_needs_its_own_phase(tmp_path, data_dir, tiny_config):
    from mcplanner.errors import UserError

    with pytest.raises(UserError, match='critic.steps'):
        loop.train(tiny_config, 'pointmaze-medium-navigate-v0', str(tmp_path), data_dir, critic_only=True)


def test_critic_phase_refuses_a_different_architecture(tmp_path, data_dir, tiny_config):
    from mcplanner.errors import UserError

    config = configs.apply_overrides(tiny_config, {'critic.steps': 4, 'critic.batch_size': 16})
    loop.train(config, 'pointmaze-medium-navigate-v0', str(tmp_path), data_dir, show_progress=False, critic_only=True)
    other = configs.apply_overrides(config, {'critic.steps': 8, 'critic.position_freqs': 2})
    with pytest.raises(UserError, match='position_freqs'):
        loop.train(
            other, 'pointmaze-medium-navigate-v0', str(tmp_path), data_dir, show_progress=False, critic_only=True
        )
