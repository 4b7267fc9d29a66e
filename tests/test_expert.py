"""The SAC expert: update contract, learning on a toy task, resume, and a tiny AntMaze dataset through ogbench."""

import dataclasses
import json
import os

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
import ogbench
import pytest

from mcplanner.errors import UserError
from mcplanner.expert.replay import ReplayBuffer
from mcplanner.expert.sac import SAC, SACConfig, policy, sample_action, update_many
from mcplanner.expert.train import ExpertConfig, load_expert, minutes_until, train_expert
from mcplanner.training.logger import read_csv

TINY_SAC = SACConfig(hidden=(32, 32), batch_size=64, lr=1e-3)


class DirectionToy(gymnasium.Env):
    """obs = a unit direction d in 2D, resampled each episode; reward = a . d for a in [-1, 1]^2. The best action
    earns |d_x| + |d_y| >= 1 per step; uniform random actions earn 0 on average. Episodes last 20 steps."""

    observation_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        v = np.random.randn(2)
        self.d = (v / np.linalg.norm(v)).astype(np.float32)
        self.t = 0
        return self.d.copy(), {}

    def step(self, action):
        self.t += 1
        return self.d.copy(), float(np.dot(action, self.d)), False, self.t >= 20, {}


def _batch(rng, b, obs_dim=3, act_dim=2):
    return {
        'obs': rng.normal(size=(b, obs_dim)).astype(np.float32),
        'action': rng.uniform(-1, 1, (b, act_dim)).astype(np.float32),
        'reward': rng.normal(size=b).astype(np.float32),
        'next_obs': rng.normal(size=(b, obs_dim)).astype(np.float32),
        'mask': np.ones(b, np.float32),
    }


def test_tanh_gaussian_log_prob_matches_change_of_variables():
    sac = SAC(3, 2, TINY_SAC)
    state = sac.init(0)
    obs = jnp.ones((5, 3))
    act, logp = sample_action(sac.actor_net, state.actor, obs, jax.random.PRNGKey(1))
    mean, log_std = sac.actor_net.apply(state.actor, obs)
    pre = jnp.arctanh(jnp.clip(act, -0.999999, 0.999999))
    gauss = jax.scipy.stats.norm.logpdf(pre, mean, jnp.exp(log_std)).sum(-1)
    expected = gauss - jnp.log(1 - act**2).sum(-1)
    np.testing.assert_allclose(logp, expected, rtol=1e-3, atol=1e-3)
    assert (jnp.abs(act) <= 1).all()


def test_sac_update_contract():
    sac = SAC(3, 2, TINY_SAC)
    state = sac.init(0)
    rng = np.random.default_rng(0)
    batches = jax.tree.map(lambda *x: np.stack(x), *[_batch(rng, 64) for _ in range(4)])
    new, metrics = update_many(sac, state, batches)
    assert int(new.step) == 4
    assert set(metrics) == {'critic_loss', 'actor_loss', 'q_mean', 'entropy', 'alpha'}
    assert all(np.isfinite(float(v)) for v in metrics.values())
    # Every parameter group moved; the target critic moved by Polyak averaging only (tau = 0.005 per step).
    for old, upd in [(state.actor, new.actor), (state.critic, new.critic), (state.log_alpha, new.log_alpha)]:
        assert any(not np.allclose(a, b) for a, b in zip(jax.tree.leaves(old), jax.tree.leaves(upd), strict=True))
    gap_new = jax.tree.leaves(jax.tree.map(lambda t, c: jnp.abs(t - c).max(), new.target_critic, new.critic))
    gap_old = jax.tree.leaves(jax.tree.map(lambda t, c: jnp.abs(t - c).max(), state.target_critic, new.critic))
    assert max(gap_new) < max(gap_old)
    # Actions from the deterministic policy are tanh(mean), inside the box.
    a = policy(sac, new.actor, jnp.ones((7, 3)), jax.random.PRNGKey(0), deterministic=True)
    assert a.shape == (7, 2) and (jnp.abs(a) <= 1).all()


def test_replay_buffer_wraps_and_samples_filled_part():
    buf = ReplayBuffer(4, 1, 1)
    for i in range(6):
        buf.add([i], [0.0], float(i), [i + 1], 1.0)
    assert buf.size == 4 and buf.pos == 2
    assert sorted(buf.arrays['reward'].tolist()) == [2.0, 3.0, 4.0, 5.0]
    copy = ReplayBuffer(4, 1, 1)
    copy.load(buf.state(buf.size))
    assert copy.size == 4 and copy.pos == 2
    np.testing.assert_array_equal(copy.arrays['obs'], buf.arrays['obs'])


def test_short_training_improves_return_on_toy(tmp_path):
    config = ExpertConfig(
        steps=2400, start_steps=400, update_every=8, checkpoint_every=800, seed=0, reward_scale=1.0, sac=TINY_SAC
    )
    train_expert(str(tmp_path), config, show_progress=False, env_factory=DirectionToy, env_id='toy')
    with open(tmp_path / 'episodes.csv') as f:
        rows = [line.split(',') for line in f.read().split('\n')[1:] if line]
    header = open(tmp_path / 'episodes.csv').readline().strip().split(',')
    returns = np.array([float(r[header.index('episode_return')]) for r in rows])
    random_phase, last = returns[:20].mean(), returns[-10:].mean()  # 20 steps per episode
    assert random_phase < 3.0  # uniform actions: E[a . d] = 0
    assert last > 15.0  # at least 0.75 per step of the best >= 1
    # The saved actor reproduces the training's performance.
    sac, actor, record = load_expert(str(tmp_path))
    assert record['step'] == 2400 and record['env'] == 'toy'
    d = np.array([[0.6, 0.8]], np.float32)
    assert float(np.asarray(policy(sac, actor, d, jax.random.PRNGKey(0), deterministic=True))[0] @ d[0]) > 0.75


def test_resume_continues_and_refuses_without_flag(tmp_path):
    config = ExpertConfig(
        steps=96, start_steps=48, update_every=16, checkpoint_every=48, seed=1, reward_scale=1.0, sac=TINY_SAC
    )
    train_expert(
        str(tmp_path / 'a'),
        dataclasses.replace(config, steps=48),
        show_progress=False,
        env_factory=DirectionToy,
        env_id='toy',
    )
    with pytest.raises(UserError, match='--resume'):
        train_expert(str(tmp_path / 'a'), config, show_progress=False, env_factory=DirectionToy, env_id='toy')
    train_expert(str(tmp_path / 'a'), config, resume=True, show_progress=False, env_factory=DirectionToy, env_id='toy')
    _, _, record = load_expert(str(tmp_path / 'a'))
    assert record['step'] == 96
    log = str(tmp_path / 'a' / 'episodes.csv')
    minutes = [float(r['wall_minutes']) for r in read_csv(log)]
    assert minutes == sorted(minutes) and minutes[-1] == pytest.approx(minutes_until(log))


def test_missing_expert_is_a_clear_error(tmp_path):
    with pytest.raises(UserError, match='mcplanner expert train ant'):
        load_expert(str(tmp_path / 'none'))


def test_tiny_antmaze_dataset_loads_through_ogbench(tmp_path, untrained_ant_expert):
    from mcplanner.data.make import make_dataset

    out = make_dataset(
        'antmaze-medium-navigate-v0',
        str(tmp_path),
        episodes=1,
        seed=0,
        show_progress=False,
        expert_dir=untrained_ant_expert,
    )
    assert out['expert']['step'] == 32 and out['expert']['workdir'] == os.path.abspath(untrained_ant_expert)
    env, train, val = ogbench.make_env_and_datasets('antmaze-medium-navigate-v0', dataset_dir=str(tmp_path))
    assert train['observations'].shape == (1000, 29) and train['actions'].shape == (1000, 8)
    assert np.abs(train['actions']).max() <= 1.0
    env.close()
    with np.load(tmp_path / 'antmaze-medium-navigate-v0.npz') as f:
        assert 'expert' not in f.files  # the expert is recorded in the sidecar only
    with open(tmp_path / 'antmaze-medium-navigate-v0.meta.json') as f:
        assert json.load(f)['expert']['agent'] == 'ant'


def test_antmaze_without_expert_names_the_command(tmp_path):
    from mcplanner.data.make import make_dataset

    with pytest.raises(UserError, match='mcplanner expert train ant'):
        make_dataset(
            'antmaze-large-stitch-v0',
            str(tmp_path),
            episodes=1,
            show_progress=False,
            expert_dir=str(tmp_path / 'missing'),
        )


def test_logger_adds_a_column_that_appears_later(tmp_path):
    from mcplanner.training.logger import MetricsLogger

    path = str(tmp_path / 'log.csv')
    log = MetricsLogger(path)
    log.log(1, {'a': 1.0})
    log = MetricsLogger(path, resume_step=1)
    log.log(2, {'a': 2.0, 'wall_minutes': 0.5})
    rows = read_csv(path)
    assert [r['step'] for r in rows] == ['1', '2']
    assert rows[0]['wall_minutes'] == '' and rows[1]['wall_minutes'] == '0.5'


def test_only_the_main_process_touches_the_metrics_file(tmp_path, monkeypatch):
    from mcplanner.training import logger

    path = str(tmp_path / 'log.csv')
    log = logger.process_logger(path)
    log.log(1, {'a': 1.0})
    log.log(2, {'a': 2.0})
    # Another host's process resuming from step 1 must neither truncate nor append to process 0's file.
    monkeypatch.setattr(jax, 'process_index', lambda: 1)
    other = logger.process_logger(path, resume_step=1)
    other.log(3, {'a': 3.0})
    assert isinstance(other, logger.NullLogger)
    assert [r['step'] for r in read_csv(path)] == ['1', '2']
