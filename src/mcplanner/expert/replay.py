"""A preallocated FIFO replay buffer of (obs, action, reward, next_obs, mask) with vectorized sampling."""

import numpy as np


class ReplayBuffer:
    KEYS = ('obs', 'action', 'reward', 'next_obs', 'mask')

    def __init__(self, capacity, obs_dim, act_dim):
        self.capacity = int(capacity)
        self.arrays = {
            'obs': np.zeros((capacity, obs_dim), np.float32),
            'action': np.zeros((capacity, act_dim), np.float32),
            'reward': np.zeros((capacity,), np.float32),
            'next_obs': np.zeros((capacity, obs_dim), np.float32),
            'mask': np.zeros((capacity,), np.float32),  # 0 where the episode terminated (no bootstrap)
        }
        self.size = 0
        self.pos = 0

    def add(self, obs, action, reward, next_obs, mask):
        i = self.pos
        for key, value in zip(self.KEYS, (obs, action, reward, next_obs, mask), strict=True):
            self.arrays[key][i] = value
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, rng, batch_size, n_batches):
        """[n_batches, batch_size, ...] arrays, uniform over the filled part."""
        idx = rng.integers(self.size, size=(n_batches, batch_size))
        return {k: v[idx] for k, v in self.arrays.items()}

    def state(self, rows):
        """The first `rows` entries (the filled part: checkpoints do not store empty capacity)."""
        return {**{k: v[:rows] for k, v in self.arrays.items()}, 'pos': np.asarray(self.pos)}

    def load(self, state):
        rows = len(state['reward'])
        for k in self.KEYS:
            self.arrays[k][:rows] = state[k]
        self.size, self.pos = rows, int(state['pos'])
