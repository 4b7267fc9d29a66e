"""The EDM (Karras) time grid mapped to FM time by t = sigma / (1 + sigma), ends exactly 0 and 1."""

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np


def karras_sigmas(n, sigma_min=0.002, sigma_max=80.0, rho=7.0):
    i = jnp.arange(n + 1) / n
    a, b = sigma_min ** (1.0 / rho), sigma_max ** (1.0 / rho)
    return (a + i * (b - a)) ** rho


def fm_time_grid(n, sigma_min=0.002, sigma_max=80.0, rho=7.0):
    """[n + 1] increasing times t_0 = 0 < t_1 < ... < t_n = 1."""
    sigma = karras_sigmas(n, sigma_min, sigma_max, rho)
    t = sigma / (1.0 + sigma)
    return t.at[0].set(0.0).at[-1].set(1.0)


def num_steps(step, n0, double_every, n_max):
    """N = min(N_max, N_0 * 2^(step // double_every)) (Table 4: N doubles every 100k iterations from 4)."""
    return min(int(n_max), int(n0) * 2 ** (int(step) // int(double_every)))


class TrainGrid(NamedTuple):
    """The N-step grid as a traced argument: `times` holds t_0 .. t_N and then 1.0 up to a fixed length, `n` is N.
    Every N of a run has the same shapes, so the update compiles once, not once per doubling of N."""

    times: np.ndarray  # [length] float32
    n: np.ndarray  # int32 scalar


def train_grid(n, length, sigma_min=0.002, sigma_max=80.0, rho=7.0):
    """fm_time_grid(n) padded with 1.0 to `length` entries (>= n + 1); indices above n are never drawn."""
    if length < n + 1:
        raise ValueError(f'a grid of N = {n} needs length >= {n + 1}, got {length}')
    times = np.ones(length, np.float32)
    times[: n + 1] = np.asarray(fm_time_grid(n, sigma_min, sigma_max, rho))
    return TrainGrid(times, np.int32(n))
