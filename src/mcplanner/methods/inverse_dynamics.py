"""The inverse-dynamics model of the state-only baselines (DD, DiffuserLite, DV): a_t = f(s_t, s_{t+g}, g), an MLP
trained by regression on the data's (s_t, s_{t+g}, a_t) with g uniform in 1..inverse.max_gap (1: DD's and
DiffuserLite's f(s_t, s_{t+1}); the plan's stride for DV's jumpy plans). Normalized units throughout.

With xy_target (mazes) the target is only s_{t+g}'s xy offset from s_t's: a walking ant's joint angles and
velocities g steps on are a phase of its gait that a plan cannot be expected to get right, while where it should
be is what the plan is for; the data's expert itself walks from its state and the direction to a waypoint."""

import functools

import flax
import flax.linen as nn
import jax
import jax.numpy as jnp
import optax


class InverseDynamics(nn.Module):
    """(obs [B, d], target [B, d], gap [B]) -> action [B, act_dim]."""

    act_dim: int
    hidden: tuple = (256, 256)
    max_gap: int = 1
    xy_target: bool = False

    @nn.compact
    def __call__(self, obs, target, gap):
        if self.xy_target:
            target = target[:, :2] - obs[:, :2]
        g = (gap.astype(jnp.float32) / self.max_gap)[:, None]
        h = jnp.concatenate([obs, target, g], axis=-1)
        for width in self.hidden:
            h = nn.gelu(nn.LayerNorm()(nn.Dense(width)(h)))
        return nn.Dense(self.act_dim)(h)


@flax.struct.dataclass
class InverseState:
    params: dict
    opt_state: optax.OptState
    net: InverseDynamics = flax.struct.field(pytree_node=False)
    tx: optax.GradientTransformation = flax.struct.field(pytree_node=False)


def create(rng, obs_dim, act_dim, inverse_config):
    ic = inverse_config
    net = InverseDynamics(int(act_dim), tuple(ic.hidden), int(ic.max_gap), bool(ic.xy_target))
    tx = optax.adam(ic.lr)
    params, opt_state = _initial_params(net, tx, rng, obs_dim)
    return InverseState(params, opt_state, net, tx)


@functools.partial(jax.jit, static_argnums=(0, 1, 3))
def _initial_params(net, tx, rng, obs_dim):
    z = jnp.zeros((1, obs_dim))
    params = net.init(rng, z, z, jnp.ones((1,), jnp.int32))
    return params, tx.init(params)


def step(state, batch, inverse_config):
    """One regression step on a PairBatch (as a dict): mean over the batch of ||a - f(s, s', g)||^2."""
    del inverse_config  # the update's settings live in the state (its optimizer); the argument fits training/phase

    def loss_fn(params):
        pred = state.net.apply(params, batch['obs'], batch['target'], batch['gap'])
        return jnp.sum((pred - batch['action']) ** 2, axis=-1).mean()

    loss, grads = jax.value_and_grad(loss_fn)(state.params)
    updates, opt_state = state.tx.update(grads, state.opt_state, state.params)
    return state.replace(params=optax.apply_updates(state.params, updates), opt_state=opt_state), {'inverse/loss': loss}
