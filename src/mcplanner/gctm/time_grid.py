"""The EDM (Karras) time grid mapped to FM time by t = sigma / (1 + sigma), ends exactly 0 and 1."""

import jax.numpy as jnp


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
