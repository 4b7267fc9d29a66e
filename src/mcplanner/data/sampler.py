"""Training batches: windows of H (state, action) keyframes at several temporal strides, never crossing episodes.

A window at stride k starting at index i holds states s_i, s_{i+k}, ..., s_{i+(H-1)k} and, per keyframe, the mean
action over the k steps that follow it (for k = 1, the executed action). Its start is s_i, its goal the window's
last state (hindsight relabelling). All sampling is vectorized: one numpy gather per batch.
"""

import dataclasses

import numpy as np

from mcplanner.data.files import episode_bounds
from mcplanner.data.normalizer import Normalizer


@dataclasses.dataclass
class WindowBatch:
    states: np.ndarray  # [B, H, obs_dim], normalized
    actions: np.ndarray  # [B, H, act_dim], normalized
    start: np.ndarray  # [B, obs_dim] = states[:, 0]
    goal: np.ndarray  # [B, obs_dim] = states[:, -1]
    stride: np.ndarray  # [B] int32, env steps between keyframes


class WindowSampler:
    def __init__(self, observations, actions, terminals, horizon, strides, normalizer=None):
        self.obs = np.asarray(observations, dtype=np.float32)
        self.act = np.asarray(actions, dtype=np.float32)
        self.horizon = int(horizon)
        self.normalizer = normalizer or Normalizer.fit(self.obs, self.act)
        starts, ends = episode_bounds(terminals)
        episode_end = np.repeat(ends, ends - starts + 1)  # inclusive end of each index's episode
        # Prefix sums of actions, for O(1) segment means: sum(a[i:i+k]) = csum[i+k] - csum[i].
        self._act_csum = np.concatenate([np.zeros((1, self.act.shape[1])), np.cumsum(self.act, 0, dtype=np.float64)])
        self._episode_end = episode_end
        self.strides = []
        self._valid_starts = []
        for k in strides:
            span = (self.horizon - 1) * int(k)
            # The last keyframe's action averages k steps, all inside the episode: i + span + k - 1 <= end.
            valid = np.flatnonzero(np.arange(len(self.obs)) + span + int(k) - 1 <= episode_end)
            if len(valid):
                self.strides.append(int(k))
                self._valid_starts.append(valid)
        if not self.strides:
            raise ValueError(
                f'no episode is long enough for a window of horizon {horizon} at any stride in {list(strides)}'
            )

    def windows(self, starts, strides):
        """The windows with the given start indices and strides (arrays [B])."""
        starts = np.asarray(starts, np.int64)
        strides = np.asarray(strides, np.int64)
        idx = starts[:, None] + strides[:, None] * np.arange(self.horizon)[None, :]  # [B, H]
        assert (idx[:, -1] + strides - 1 <= self._episode_end[starts]).all(), 'window crosses an episode boundary'
        act_mean = (self._act_csum[idx + strides[:, None]] - self._act_csum[idx]) / strides[:, None, None]
        states = self.normalizer.norm_obs(self.obs[idx])
        actions = self.normalizer.norm_act(act_mean.astype(np.float32))
        return WindowBatch(states, actions, states[:, 0], states[:, -1], strides.astype(np.int32))

    def sample_at_stride(self, rng, stride, batch_size):
        """Windows of one trained stride, starts uniform over its valid starts."""
        valid = self._valid_starts[self.strides.index(int(stride))]
        return self.windows(valid[rng.integers(len(valid), size=batch_size)], np.full(batch_size, int(stride)))

    def sample(self, rng, batch_size):
        which = rng.integers(len(self.strides), size=batch_size)
        starts = np.empty(batch_size, np.int64)
        for w, valid in enumerate(self._valid_starts):  # a loop over strides (a handful), not samples
            mask = which == w
            starts[mask] = valid[rng.integers(len(valid), size=int(mask.sum()))]
        return self.windows(starts, np.asarray(self.strides)[which])


@dataclasses.dataclass
class GoalBatch:
    obs: np.ndarray  # [B, obs_dim] normalized
    next_obs: np.ndarray
    goal: np.ndarray
    reward: np.ndarray  # [B] 0 at the goal, -1 otherwise
    mask: np.ndarray  # [B] 0 where the goal is reached (no bootstrap)
    offset: np.ndarray  # [B] steps from obs to goal along the episode, -1 for random goals


class GoalSampler:
    """(s, s', g) batches for a goal-conditioned value function, with OGBench's goal mix: the current state,
    a future state of the same episode (geometric offset), or a random dataset state."""

    def __init__(self, observations, terminals, normalizer, discount, p_cur=0.2, p_traj=0.5):
        self.obs = normalizer.norm_obs(np.asarray(observations, dtype=np.float32))
        starts, ends = episode_bounds(terminals)
        self._end = np.repeat(ends, ends - starts + 1)
        self._valid = np.flatnonzero(np.arange(len(self.obs)) < self._end)  # has a next state in its episode
        self.discount, self.p_cur, self.p_traj = discount, p_cur, p_traj

    def sample(self, rng, batch_size):
        i = self._valid[rng.integers(len(self._valid), size=batch_size)]
        offset = rng.geometric(1.0 - self.discount, size=batch_size)
        future = np.minimum(i + offset, self._end[i])
        random = rng.integers(len(self.obs), size=batch_size)
        u = rng.random(batch_size)
        g = np.where(u < self.p_cur, i, np.where(u < self.p_cur + self.p_traj, future, random))
        at_goal = g == i
        in_episode = u < self.p_cur + self.p_traj
        return GoalBatch(
            obs=self.obs[i],
            next_obs=self.obs[i + 1],
            goal=self.obs[g],
            reward=np.where(at_goal, 0.0, -1.0).astype(np.float32),
            mask=np.where(at_goal, 0.0, 1.0).astype(np.float32),
            offset=np.where(in_episode, g - i, -1).astype(np.int32),
        )


@dataclasses.dataclass
class PairBatch:
    obs: np.ndarray  # [B, obs_dim] normalized s_t
    target: np.ndarray  # [B, obs_dim] normalized s_{t+g}
    gap: np.ndarray  # [B] int32 g in 1..max_gap
    action: np.ndarray  # [B, act_dim] normalized a_t


class PairSampler:
    """(s_t, s_{t+g}, g, a_t) batches for an inverse-dynamics model, g uniform in 1..max_gap (at most the steps
    left in the episode), never crossing an episode's end."""

    def __init__(self, observations, actions, terminals, normalizer, max_gap):
        self.obs = normalizer.norm_obs(np.asarray(observations, dtype=np.float32))
        self.act = normalizer.norm_act(np.asarray(actions, dtype=np.float32))
        starts, ends = episode_bounds(terminals)
        self._end = np.repeat(ends, ends - starts + 1)
        self._valid = np.flatnonzero(np.arange(len(self.obs)) < self._end)  # has a next state in its episode
        self.max_gap = int(max_gap)

    def sample(self, rng, batch_size):
        i = self._valid[rng.integers(len(self._valid), size=batch_size)]
        gap = np.minimum(rng.integers(1, self.max_gap + 1, size=batch_size), self._end[i] - i)
        return PairBatch(self.obs[i], self.obs[i + gap], gap.astype(np.int32), self.act[i])
