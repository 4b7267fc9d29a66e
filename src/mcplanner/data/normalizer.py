"""Per-dimension normalization fitted on the train split; saved with every checkpoint."""

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Normalizer:
    obs_mean: np.ndarray
    obs_std: np.ndarray
    act_mean: np.ndarray
    act_std: np.ndarray

    @classmethod
    def fit(cls, observations, actions, min_std=1e-2):
        obs = np.asarray(observations, dtype=np.float64)
        act = np.asarray(actions, dtype=np.float64)
        return cls(
            obs_mean=obs.mean(0).astype(np.float32),
            obs_std=np.maximum(obs.std(0), min_std).astype(np.float32),
            act_mean=np.zeros(act.shape[1], np.float32),  # zero stays zero: the prior's actions are zero
            act_std=np.maximum(np.abs(act).max(0), min_std).astype(np.float32),
        )

    def norm_obs(self, x):
        return (x - self.obs_mean) / self.obs_std

    def denorm_obs(self, x):
        return x * self.obs_std + self.obs_mean

    def norm_act(self, a):
        return (a - self.act_mean) / self.act_std

    def denorm_act(self, a):
        return a * self.act_std + self.act_mean

    def to_dict(self):
        return {k: np.asarray(v).tolist() for k, v in dataclasses.asdict(self).items()}

    @classmethod
    def from_dict(cls, d):
        return cls(**{k: np.asarray(v, dtype=np.float32) for k, v in d.items()})
