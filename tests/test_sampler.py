"""Windows at several strides never cross episodes; segment-mean actions; normalization; goal batches."""

import numpy as np
import pytest

from mcplanner.data.normalizer import Normalizer
from mcplanner.data.sampler import GoalSampler, WindowSampler


def synthetic(lengths, obs_dim=2):
    """Episodes whose observations encode (episode id, time) and actions encode time."""
    obs, act, term = [], [], []
    for e, n in enumerate(lengths):
        t = np.arange(n)
        obs.append(np.stack([np.full(n, e), t] + [t * 0.0] * (obs_dim - 2), 1))
        act.append(np.stack([t, -t], 1) / 100.0)
        term.append(t == n - 1)
    return np.concatenate(obs).astype(np.float32), np.concatenate(act).astype(np.float32), np.concatenate(term)


def identity_normalizer(obs_dim=2, act_dim=2):
    one = np.ones
    return Normalizer(
        np.zeros(obs_dim, np.float32), one(obs_dim, np.float32), np.zeros(act_dim, np.float32), one(act_dim, np.float32)
    )


def test_windows_never_cross_episodes():
    obs, act, term = synthetic([50, 7, 120, 33])
    s = WindowSampler(obs, act, term, horizon=8, strides=[1, 2, 4, 16], normalizer=identity_normalizer())
    assert s.strides == [1, 2, 4]  # stride 16 needs 7 * 16 + 16 steps: no episode is that long
    rng = np.random.default_rng(0)
    for _ in range(50):
        b = s.sample(rng, 64)
        episode = b.states[..., 0]
        assert (episode == episode[:, :1]).all()
        times = b.states[..., 1]
        np.testing.assert_array_equal(np.diff(times, axis=1), np.broadcast_to(b.stride[:, None], (64, 7)))
        np.testing.assert_array_equal(b.start, b.states[:, 0])
        np.testing.assert_array_equal(b.goal, b.states[:, -1])


def test_all_strides_sampled_and_every_valid_start_reachable():
    obs, act, term = synthetic([40])
    s = WindowSampler(obs, act, term, horizon=4, strides=[1, 3], normalizer=identity_normalizer())
    b = s.sample(np.random.default_rng(1), 4000)
    assert set(b.stride.tolist()) == {1, 3}
    starts_k3 = set(b.states[b.stride == 3, 0, 1].astype(int).tolist())
    assert starts_k3 == set(range(40 - 3 * 3 - 3 + 1))  # last action segment ends inside the episode


def test_action_is_mean_over_stride():
    obs, act, term = synthetic([100])
    s = WindowSampler(obs, act, term, horizon=3, strides=[4], normalizer=identity_normalizer())
    b = s.windows(np.array([10]), np.array([4]))
    # keyframes at t = 10, 14, 18; mean of t..t+3 = t + 1.5
    np.testing.assert_allclose(b.actions[0, :, 0], np.array([11.5, 15.5, 19.5]) / 100.0, rtol=1e-6)


def test_window_crossing_is_refused():
    obs, act, term = synthetic([10, 10])
    s = WindowSampler(obs, act, term, horizon=3, strides=[2], normalizer=identity_normalizer())
    with pytest.raises(AssertionError):
        s.windows(np.array([6]), np.array([2]))


def test_too_short_episodes_error():
    obs, act, term = synthetic([5, 5])
    with pytest.raises(ValueError, match='horizon'):
        WindowSampler(obs, act, term, horizon=8, strides=[1])


def test_normalizer_fit_and_roundtrip():
    rng = np.random.default_rng(0)
    obs = rng.normal(3.0, 2.0, (1000, 2)).astype(np.float32)
    act = rng.uniform(-0.5, 0.5, (1000, 2)).astype(np.float32)
    n = Normalizer.fit(obs, act)
    z = n.norm_obs(obs)
    np.testing.assert_allclose(z.mean(0), 0.0, atol=1e-4)
    np.testing.assert_allclose(z.std(0), 1.0, atol=1e-3)
    assert np.abs(n.norm_act(act)).max() == pytest.approx(1.0)
    np.testing.assert_allclose(n.norm_act(np.zeros(2)), 0.0)  # the prior's zero actions stay zero
    again = Normalizer.from_dict(n.to_dict())
    np.testing.assert_allclose(again.denorm_obs(again.norm_obs(obs)), obs, rtol=1e-5, atol=1e-5)


def test_goal_sampler_goals_and_rewards():
    obs, act, term = synthetic([30, 30])
    g = GoalSampler(obs, term, identity_normalizer(), discount=0.9)
    b = g.sample(np.random.default_rng(0), 2000)
    np.testing.assert_array_equal(b.next_obs[:, 1], b.obs[:, 1] + 1)  # never the last step of an episode
    at_goal = (b.goal == b.obs).all(1)
    np.testing.assert_array_equal(b.reward, np.where(at_goal, 0.0, -1.0))
    np.testing.assert_array_equal(b.mask, np.where(at_goal, 0.0, 1.0))
    same_episode = b.goal[:, 0] == b.obs[:, 0]
    future = same_episode & (b.goal[:, 1] > b.obs[:, 1])
    assert 0.1 < at_goal.mean() < 0.35 and 0.4 < future.mean() < 0.8


def test_goal_offsets():
    obs, act, term = synthetic([30, 30])
    b = GoalSampler(obs, term, identity_normalizer(), discount=0.9).sample(np.random.default_rng(1), 1000)
    inside = b.offset >= 0
    np.testing.assert_array_equal(b.goal[inside, 1] - b.obs[inside, 1], b.offset[inside])
    assert (b.goal[inside, 0] == b.obs[inside, 0]).all() and 0.2 < (~inside).mean() < 0.4
