"""The critic's state and its expectile-regression (GCIVL-style) update, run inside the main jitted step."""

import functools

import flax
import jax
import jax.numpy as jnp
import optax

from mcplanner.networks.critic import GoalValue


@flax.struct.dataclass
class CriticState:
    params: dict
    target_params: dict
    opt_state: optax.OptState
    net: GoalValue = flax.struct.field(pytree_node=False)
    tx: optax.GradientTransformation = flax.struct.field(pytree_node=False)


@functools.cache
def _adam(lr):
    """One optimizer per learning rate: a static field of CriticState, so equal objects keep jitted steps compiled."""
    return optax.adam(lr)


def create(rng, obs_dim, critic_config):
    net = GoalValue(hidden=tuple(critic_config.hidden), position_freqs=int(critic_config.position_freqs))
    tx = _adam(critic_config.lr)
    params, opt_state = _initial_params(net, tx, rng, obs_dim)
    return CriticState(params, params, opt_state, net, tx)


@functools.partial(jax.jit, static_argnums=(0, 1, 3))
def _initial_params(net, tx, rng, obs_dim):
    """(params, optimizer state) as one compiled program, as training/components.py does for the GCTM."""
    params = net.init(rng, jnp.zeros((1, obs_dim)), jnp.zeros((1, obs_dim)))
    return params, tx.init(params)


def expectile_loss(diff, expectile):
    weight = jnp.where(diff > 0, expectile, 1.0 - expectile)
    return weight * diff**2


def mc_lower_bound(offset, discount):
    """Value of reaching a goal `offset` steps ahead along the data: -(1 - gamma^k) / (1 - gamma); -inf if k < 0."""
    k = offset.astype(jnp.float32)
    return jnp.where(offset >= 0, -(1.0 - discount**k) / (1.0 - discount), -jnp.inf)


def step(state, batch, critic_config):
    """V(s, g) <- expectile of max(r + gamma * mask * V_target(s', g), MC bound).

    The episode itself shows that a goal `k` steps ahead is reachable in k steps: a lower bound on the optimal
    value that the TD target can never fall below. (It does not speed up the descent from V's optimistic start
    near 0; a faster target network does: see docs/CONFIGS.md.)
    """
    td = batch['reward'] + critic_config.discount * batch['mask'] * state.net.apply(
        state.target_params, batch['next_obs'], batch['goal']
    )
    target = jnp.maximum(td, mc_lower_bound(batch['offset'], critic_config.discount))

    def loss_fn(params):
        v = state.net.apply(params, batch['obs'], batch['goal'])
        return expectile_loss(target - v, critic_config.expectile).mean(), v

    (loss, v), grads = jax.value_and_grad(loss_fn, has_aux=True)(state.params)
    updates, opt_state = state.tx.update(grads, state.opt_state, state.params)
    params = optax.apply_updates(state.params, updates)
    target_params = optax.incremental_update(params, state.target_params, critic_config.target_tau)
    new = state.replace(params=params, target_params=target_params, opt_state=opt_state)
    return new, {'critic/value_loss': loss, 'critic/value_mean': v.mean()}
