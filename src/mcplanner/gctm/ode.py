"""The FM ODE dx/dt = (x_t - g(x_t, t, t)) / t (Eq. 8) and its Heun integrator."""

import jax.numpy as jnp


def velocity(denoiser, x, t):
    """denoiser(x, t) = g(x, t, t); t [B] > 0."""
    return (x - denoiser(x, t)) / t[:, None, None]


def heun_step(denoiser, x, t, u):
    """One second-order Heun step from t to u < t; Euler where u = 0 (the velocity is undefined there)."""
    d_t = velocity(denoiser, x, t)
    h = (u - t)[:, None, None]
    x_euler = x + h * d_t
    u_safe = jnp.where(u > 0, u, 1.0)
    d_u = velocity(denoiser, x_euler, u_safe)
    x_heun = x + 0.5 * h * (d_t + d_u)
    return jnp.where((u > 0)[:, None, None], x_heun, x_euler)


def heun_solve(denoiser, x, times):
    """Integrate through a decreasing sequence of times [K + 1, B] (per-sample schedules); equal
    consecutive times are no-op steps, which lets samples with different step counts share one scan."""
    for k in range(times.shape[0] - 1):
        t, u = times[k], times[k + 1]
        moved = heun_step(denoiser, x, jnp.maximum(t, 1e-12), u)
        x = jnp.where((u < t)[:, None, None], moved, x)
    return x
