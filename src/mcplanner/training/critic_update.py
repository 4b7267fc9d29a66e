"""The critic's state and its expectile-regression (GCIVL-style) update, run inside the main jitted step."""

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


def create(rng, obs_dim, critic_config):
    net = GoalValue(hidden=tuple(critic_config.hidden))
    params = net.init(rng, jnp.zeros((1, obs_dim)), jnp.zeros((1, obs_dim)))
    tx = optax.adam(critic_config.lr)
    return CriticState(params, params, tx.init(params), net, tx)


def expectile_loss(diff, expectile):
    weight = jnp.where(diff > 0, expectile, 1.0 - expectile)
    return weight * diff**2


def step(state, batch, critic_config):
    """V(s, g) <- expectile of r + gamma * mask * V_target(s', g)."""
    target = batch['reward'] + critic_config.discount * batch['mask'] * state.net.apply(
        state.target_params, batch['next_obs'], batch['goal']
    )

    def loss_fn(params):
        v = state.net.apply(params, batch['obs'], batch['goal'])
        return expectile_loss(target - v, critic_config.expectile).mean(), v

    (loss, v), grads = jax.value_and_grad(loss_fn, has_aux=True)(state.params)
    updates, opt_state = state.tx.update(grads, state.opt_state, state.params)
    params = optax.apply_updates(state.params, updates)
    target_params = optax.incremental_update(params, state.target_params, critic_config.target_tau)
    new = state.replace(params=params, target_params=target_params, opt_state=opt_state)
    return new, {'critic/value_loss': loss, 'critic/value_mean': v.mean()}


def steps_to_goal(value, discount):
    """Invert V = -(1 - gamma^d) / (1 - gamma) into d, the estimated number of steps to the goal."""
    inner = jnp.clip(1.0 + (1.0 - discount) * value, 1e-6, 1.0)
    return jnp.log(inner) / jnp.log(discount)
