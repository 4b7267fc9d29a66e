"""One jitted update: the run's method's loss (for MCPlanner the four terms of Eq. 15), the EMA update and
(optionally) the critic's update."""

import functools

import flax
import jax
import jax.numpy as jnp
import optax

from mcplanner.configs import ConsistencyTarget, Method
from mcplanner.gctm.coupling import pair_latents
from mcplanner.gctm.losses import control_orthogonality, pseudo_huber, squared_error
from mcplanner.gctm.model import condition
from mcplanner.gctm.ode import heun_solve
from mcplanner.gctm.prior import interpolate, linear_prior
from mcplanner.gctm.time_grid import fm_time_grid, train_grid
from mcplanner.methods import diffuser
from mcplanner.training import critic_update


@flax.struct.dataclass
class TrainState:
    params: dict
    ema_params: dict
    opt_state: optax.OptState
    step: jnp.ndarray  # int32 scalar
    rng: jnp.ndarray  # PRNG key
    critic: critic_update.CriticState | None


@functools.cache
def make_optimizer(train_config):
    """One optimizer object per config (cached): `update` takes it as a static argument, so a second training
    call in the same process reuses the compiled update instead of compiling it again."""
    lr = train_config.lr_base / (128.0 / train_config.batch_size)
    return optax.chain(optax.clip_by_global_norm(train_config.grad_clip), optax.adam(lr))


@functools.cache
def step_grid(train_config, n):
    """The grid the update takes at grid size N: padded to N_max + 1, so every N shares one compiled update."""
    tc = train_config
    return train_grid(n, tc.n_max + 1, tc.sigma_min, tc.sigma_max, tc.rho)


def multi_scale_loss(gctm, params, x1, cond, coarse, subbatch, rng):
    """L_MS (Eq. 13) on a uniform sub-batch, one interval per sample: (K - 1) * d_i is unbiased for the sum over
    i (the i = 0 term is identically zero, since G(x, 1, 1) = x). Direct and inner queries share one call."""
    m = min(subbatch, x1.shape[0])
    k_intervals = coarse.shape[0] - 1
    i = jax.random.randint(rng, (m,), 1, k_intervals)
    t0 = jnp.ones((m,))
    xs, cs = x1[:m], cond[:m]
    twice = lambda a, b: jnp.concatenate([a, b])  # noqa: E731
    both = gctm.G(params, twice(xs, xs), twice(t0, t0), twice(coarse[i + 1], coarse[i]), twice(cs, cs))
    direct, inner = both[:m], both[m:]
    chain = gctm.G(params, inner, coarse[i], coarse[i + 1], cs)
    return ((k_intervals - 1) * pseudo_huber(direct, chain)).mean()


def ode_endpoint_loss(gctm, tc, params, ema_params, x1, cond):
    """d(G(x1, 1, 0), ODE_EMA(x1; 1 -> 0)) on a uniform sub-batch: the one-step map the planner uses, tied to the
    FM ODE it distils by a full `ode_steps`-step Heun solve of the EMA denoiser, not only by bootstrapped hops."""
    m = min(tc.ode_subbatch, x1.shape[0])
    xs, cs = x1[:m], cond[:m]
    grid = fm_time_grid(tc.ode_steps, tc.sigma_min, tc.sigma_max, tc.rho)[::-1]
    schedule = jnp.broadcast_to(grid[:, None], (grid.shape[0], m))
    solution = jax.lax.stop_gradient(heun_solve(gctm.denoiser(ema_params, cs), xs, schedule))
    return pseudo_huber(gctm.G(params, xs, jnp.ones((m,)), jnp.zeros((m,)), cs), solution).mean()


def gctm_losses(gctm, train_config, act_dim, params, ema_params, batch, rng, grid):
    """Per-term losses (means over the batch or sub-batch) and diagnostics; `grid` is the step's TrainGrid
    (`step_grid`), traced: N's doubling changes its values, not the compiled function."""
    tc = train_config
    x0 = jnp.concatenate([batch['states'], batch['actions']], axis=-1)
    b, horizon, _ = x0.shape
    k_eps, k_ot, k_fm, k_t, k_k, k_s, k_ms, k_ctrl = jax.random.split(rng, 8)
    base = linear_prior(batch['start'], batch['goal'], horizon, act_dim)
    eps = gctm.prior_sigma * jax.random.normal(k_eps, x0.shape)
    if tc.ot:
        eps, _ = pair_latents(x0, base, eps, k_ot, tc.ot_epsilon, tc.ot_iterations)
    x1 = base + eps
    cond = condition(batch['start'], batch['goal'], batch['stride'])
    times, n = grid

    # L_FM (Eq. 12): the denoiser anchored to the data, t-hat ~ Beta(3, 1).
    t_hat = jax.random.beta(k_fm, 3.0, 1.0, (b,))
    fm = squared_error(gctm.g(params, interpolate(x0, x1, t_hat), t_hat, t_hat, cond), x0)

    # L_GCTM (Eq. 11): t > u >= s on the grid; the EMA teacher takes up to `teacher_steps` Heun steps t -> u.
    i_t = jax.random.randint(k_t, (b,), 1, n + 1)
    i_u = jnp.maximum(i_t - jax.random.randint(k_k, (b,), 1, tc.teacher_steps + 1), 0)
    i_s = jnp.floor(jax.random.uniform(k_s, (b,)) * (i_u + 1)).astype(jnp.int32)
    t, u, s = times[i_t], times[i_u], times[i_s]
    x_t = interpolate(x0, x1, t)
    schedule = jnp.stack([times[jnp.maximum(i_t - j, i_u)] for j in range(tc.teacher_steps + 1)])
    x_u = jax.lax.stop_gradient(heun_solve(gctm.denoiser(ema_params, cond), x_t, schedule))
    target_params = ema_params if tc.target == ConsistencyTarget.EMA else params
    target = jax.lax.stop_gradient(gctm.G(target_params, x_u, u, s, cond))
    consistency = pseudo_huber(gctm.G(params, x_t, t, s, cond), target)

    terms = {'gctm_loss': consistency.mean(), 'fm_loss': fm.mean()}
    total = terms['gctm_loss'] + tc.lambda_fm * terms['fm_loss']

    if tc.use_ms:
        terms['ms_loss'] = multi_scale_loss(gctm, params, x1, cond, jnp.asarray(tc.coarse_grid), tc.ms_subbatch, k_ms)
        total = total + tc.lambda_ms * terms['ms_loss']
    if tc.use_ctrl:
        # L_ctrl (Eq. 14) on a uniform sub-batch, through the one-step plan tau(eps) = G(prior + eps, 1, 0).
        m = min(tc.ctrl_subbatch, b)
        ones, zeros = jnp.ones((m,)), jnp.zeros((m,))
        plan = lambda e: gctm.G(params, base[:m] + e, ones, zeros, cond[:m])  # noqa: E731
        terms['ctrl_loss'] = control_orthogonality(plan, eps[:m], k_ctrl, tc.ctrl_normalized).mean()
        total = total + tc.lambda_ctrl * terms['ctrl_loss']
    if tc.lambda_ode > 0:
        terms['ode_loss'] = ode_endpoint_loss(gctm, tc, params, ema_params, x1, cond)
        total = total + tc.lambda_ode * terms['ode_loss']
    terms['loss'] = total
    terms['transport_cost'] = squared_error(x0, x1).mean()
    return total, terms


def method_losses(gctm, train_config, act_dim, params, ema_params, batch, rng, grid):
    """(total, terms) of the run's train.method: the GCTM's four terms, or a baseline's own loss."""
    if train_config.method != Method.MCPLANNER:  # the sampled baselines share Diffuser's model (methods/diffuser.py)
        return diffuser.loss(gctm, params, batch, rng, train_config.goal_dropout)
    return gctm_losses(gctm, train_config, act_dim, params, ema_params, batch, rng, grid)


@functools.partial(jax.jit, static_argnames=('gctm', 'tx', 'train_config', 'critic_config', 'act_dim'))
def update(state, batch, goal_batch, grid, *, gctm, tx, train_config, critic_config, act_dim):
    """One training step: (state, batches, the step's `step_grid`) -> (state, metrics)."""
    rng, loss_rng, _ = jax.random.split(state.rng, 3)
    loss_fn = functools.partial(method_losses, gctm, train_config, act_dim)
    grads, terms = jax.grad(lambda p: loss_fn(p, state.ema_params, batch, loss_rng, grid), has_aux=True)(state.params)
    updates, opt_state = tx.update(grads, state.opt_state, state.params)
    params = optax.apply_updates(state.params, updates)
    ema_params = optax.incremental_update(params, state.ema_params, step_size=1.0 - train_config.ema)
    metrics = {f'train/{k}': v for k, v in terms.items()}
    metrics['train/grad_norm'] = optax.tree.norm(grads)
    critic = state.critic
    if critic is not None:
        critic, critic_metrics = critic_update.step(critic, goal_batch, critic_config)
        metrics.update(critic_metrics)
    new_state = TrainState(params, ema_params, opt_state, state.step + 1, rng, critic)
    return new_state, metrics


@functools.partial(jax.jit, static_argnames=('gctm', 'train_config', 'act_dim'))
def validation_losses(state, batch, rng, grid, *, gctm, train_config, act_dim):
    _, terms = method_losses(gctm, train_config, act_dim, state.params, state.ema_params, batch, rng, grid)
    return {f'val/{k}': v for k, v in terms.items()}
