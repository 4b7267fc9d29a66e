"""G(x_t, t, s) = (s/t) x_t + (1 - s/t) g(x_t, t, s) (Eq. 5) and EDM-style preconditioning of g."""

import jax.numpy as jnp


def G_from_g(x_t, t, s, g):
    """Eq. 5. t, s [B]; at s = t the ratio is 1, so G(x, t, t) = x; t = 0 (then s = 0) also gives x."""
    ratio = jnp.where(t > 0, s / jnp.where(t > 0, t, 1.0), 1.0)[:, None, None]
    return ratio * x_t + (1.0 - ratio) * g


def preconditioning(t, var0, var1, cov01):
    """EDM's c_in, c_skip, c_out for x_t = (1-t) x0 + t x1 with correlated endpoints.

    The best linear guess of x0 from x_t is c_skip x_t with c_skip = Cov(x0, x_t) / Var(x_t); the network
    predicts the rest, scaled by the residual's standard deviation c_out; c_in makes the input unit-variance.
    """
    var_t = (1.0 - t) ** 2 * var0 + t**2 * var1 + 2.0 * t * (1.0 - t) * cov01
    cov_0t = (1.0 - t) * var0 + t * cov01
    c_in = 1.0 / jnp.sqrt(var_t)
    c_skip = cov_0t / var_t
    c_out = jnp.sqrt(jnp.maximum(var0 - cov_0t**2 / var_t, 1e-6))
    return c_in, c_skip, c_out
