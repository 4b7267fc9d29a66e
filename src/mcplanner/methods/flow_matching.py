"""A plain conditional flow-matching trajectory model on the same GCTM backbone: FM loss only, and a many-step
Euler sampler (the Diffuser-style iterative baseline for latency and update-cost comparisons)."""

import functools

import jax
import jax.numpy as jnp
import optax

from mcplanner.gctm.losses import squared_error
from mcplanner.gctm.model import condition
from mcplanner.gctm.prior import interpolate, linear_prior


def fm_loss(gctm, act_dim, params, batch, rng):
    x0 = jnp.concatenate([batch['states'], batch['actions']], axis=-1)
    k_eps, k_t = jax.random.split(rng)
    x1 = linear_prior(batch['start'], batch['goal'], x0.shape[1], act_dim)
    x1 = x1 + gctm.prior_sigma * jax.random.normal(k_eps, x0.shape)
    t = jax.random.beta(k_t, 3.0, 1.0, (x0.shape[0],))
    cond = condition(batch['start'], batch['goal'], batch['stride'])
    return squared_error(gctm.g(params, interpolate(x0, x1, t), t, t, cond), x0).mean()


@functools.partial(jax.jit, static_argnames=('gctm', 'tx', 'act_dim'))
def fm_update(params, opt_state, batch, rng, *, gctm, tx, act_dim):
    loss, grads = jax.value_and_grad(lambda p: fm_loss(gctm, act_dim, p, batch, rng))(params)
    updates, opt_state = tx.update(grads, opt_state, params)
    return optax.apply_updates(params, updates), opt_state, loss


def euler_sample(denoise, x1, steps, known=None):
    """Integrates the FM ODE from t = 1 to 0 in `steps` Euler steps of `denoise` (x, t -> x0 estimate, e.g.
    GCTM.denoiser(params, cond)). `known` (x -> x), where given, writes what is known into x before every call and
    into the result (inpainting)."""
    times = jnp.linspace(1.0, 0.0, steps + 1)
    known = known or (lambda x: x)

    def body(x, k):
        x = known(x)
        t = jnp.full((x.shape[0],), times[k])
        x0_hat = denoise(x, t)
        # x_t = (1 - t) x0 + t x1 => moving to u keeps the x0 estimate: x_u = x0_hat + (u / t)(x_t - x0_hat).
        return x0_hat + (times[k + 1] / times[k]) * (x - x0_hat), None

    x, _ = jax.lax.scan(body, x1, jnp.arange(steps))
    return known(x)
