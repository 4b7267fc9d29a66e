"""Soft actor-critic (Haarnoja et al. 2018) in Flax/Optax: a tanh-Gaussian actor, twin Q critics with Polyak
targets, and a learned entropy temperature. `update` is one jitted gradient step of all three; `update_many`
scans several over a stack of batches, so one dispatch covers a block of environment steps."""

import dataclasses
import functools

import flax
import flax.linen as nn
import jax
import jax.numpy as jnp
import optax


@dataclasses.dataclass(frozen=True)
class SACConfig:
    hidden: tuple = (256, 256)
    lr: float = 3e-4
    discount: float = 0.99
    tau: float = 0.005
    batch_size: int = 256
    target_entropy_scale: float = 1.0  # target entropy = -scale * act_dim


class MLP(nn.Module):
    hidden: tuple
    out: int

    @nn.compact
    def __call__(self, x):
        for width in self.hidden:
            x = nn.relu(nn.Dense(width)(x))
        return nn.Dense(self.out)(x)


class Actor(nn.Module):
    """obs -> (mean, log_std) of the pre-tanh Gaussian."""

    hidden: tuple
    act_dim: int

    @nn.compact
    def __call__(self, obs):
        out = MLP(self.hidden, 2 * self.act_dim)(obs)
        mean, log_std = jnp.split(out, 2, axis=-1)
        return mean, jnp.clip(log_std, -5.0, 2.0)


class TwinQ(nn.Module):
    hidden: tuple

    @nn.compact
    def __call__(self, obs, act):
        x = jnp.concatenate([obs, act], -1)
        return jnp.stack([MLP(self.hidden, 1)(x)[..., 0] for _ in range(2)])  # [2, B]


@flax.struct.dataclass
class SACState:
    actor: dict
    critic: dict
    target_critic: dict
    log_alpha: jnp.ndarray
    actor_opt: optax.OptState
    critic_opt: optax.OptState
    alpha_opt: optax.OptState
    rng: jnp.ndarray
    step: jnp.ndarray


def sample_action(actor_net, params, obs, rng):
    """Reparameterized tanh-Gaussian sample and its log-probability (with the tanh change of variables)."""
    mean, log_std = actor_net.apply(params, obs)
    std = jnp.exp(log_std)
    pre = mean + std * jax.random.normal(rng, mean.shape)
    act = jnp.tanh(pre)
    log_prob = jnp.sum(-0.5 * ((pre - mean) / std) ** 2 - log_std - 0.5 * jnp.log(2 * jnp.pi), -1)
    log_prob -= jnp.sum(2.0 * (jnp.log(2.0) - pre - jax.nn.softplus(-2.0 * pre)), -1)  # log(1 - tanh^2), stably
    return act, log_prob


@dataclasses.dataclass(frozen=True)
class SAC:
    obs_dim: int
    act_dim: int
    config: SACConfig

    @property
    def actor_net(self):
        return Actor(tuple(self.config.hidden), self.act_dim)

    @property
    def critic_net(self):
        return TwinQ(tuple(self.config.hidden))

    @property
    def tx(self):
        return optax.adam(self.config.lr)

    def init(self, seed):
        rng, k_a, k_c = jax.random.split(jax.random.PRNGKey(seed), 3)
        obs, act = jnp.zeros((1, self.obs_dim)), jnp.zeros((1, self.act_dim))
        actor = self.actor_net.init(k_a, obs)
        critic = self.critic_net.init(k_c, obs, act)
        log_alpha = jnp.zeros(())
        tx = self.tx
        return SACState(
            actor,
            critic,
            critic,
            log_alpha,
            tx.init(actor),
            tx.init(critic),
            tx.init(log_alpha),
            rng,
            jnp.zeros((), jnp.int32),
        )

    def act(self, params, obs, rng=None):
        """Deterministic (tanh of the mean) when rng is None, else a sample. obs [B, obs_dim]."""
        if rng is None:
            return jnp.tanh(self.actor_net.apply(params, obs)[0])
        return sample_action(self.actor_net, params, obs, rng)[0]

    def losses_and_grads(self, state, batch, rng):
        c = self.config
        k_next, k_pi = jax.random.split(rng)
        alpha = jnp.exp(state.log_alpha)
        next_act, next_logp = sample_action(self.actor_net, state.actor, batch['next_obs'], k_next)
        next_q = self.critic_net.apply(state.target_critic, batch['next_obs'], next_act).min(0)
        target = batch['reward'] + c.discount * batch['mask'] * (next_q - alpha * next_logp)
        target = jax.lax.stop_gradient(target)

        def critic_loss(p):
            q = self.critic_net.apply(p, batch['obs'], batch['action'])
            return ((q - target[None]) ** 2).mean(), q.mean()

        def actor_loss(p):
            act, logp = sample_action(self.actor_net, p, batch['obs'], k_pi)
            q = self.critic_net.apply(state.critic, batch['obs'], act).min(0)
            return (alpha * logp - q).mean(), logp

        (lc, q_mean), g_c = jax.value_and_grad(critic_loss, has_aux=True)(state.critic)
        (la, logp), g_a = jax.value_and_grad(actor_loss, has_aux=True)(state.actor)
        target_entropy = -c.target_entropy_scale * self.act_dim
        entropy = -jax.lax.stop_gradient(logp).mean()
        g_alpha = jax.grad(lambda la_: la_ * (entropy - target_entropy))(state.log_alpha)
        metrics = {'critic_loss': lc, 'actor_loss': la, 'q_mean': q_mean, 'entropy': entropy, 'alpha': alpha}
        return g_c, g_a, g_alpha, metrics

    def update(self, state, batch):
        rng, key = jax.random.split(state.rng)
        g_c, g_a, g_alpha, metrics = self.losses_and_grads(state, batch, key)
        tx = self.tx
        up_c, critic_opt = tx.update(g_c, state.critic_opt, state.critic)
        up_a, actor_opt = tx.update(g_a, state.actor_opt, state.actor)
        up_al, alpha_opt = tx.update(g_alpha, state.alpha_opt, state.log_alpha)
        critic = optax.apply_updates(state.critic, up_c)
        new = SACState(
            actor=optax.apply_updates(state.actor, up_a),
            critic=critic,
            target_critic=optax.incremental_update(critic, state.target_critic, self.config.tau),
            log_alpha=optax.apply_updates(state.log_alpha, up_al),
            actor_opt=actor_opt,
            critic_opt=critic_opt,
            alpha_opt=alpha_opt,
            rng=rng,
            step=state.step + 1,
        )
        return new, metrics


@functools.partial(jax.jit, static_argnames='sac')
def update_many(sac, state, batches):
    """Scans `sac.update` over batches stacked on a leading axis; returns the state and the last metrics."""
    state, metrics = jax.lax.scan(sac.update, state, batches)
    return state, jax.tree.map(lambda m: m[-1], metrics)


@functools.partial(jax.jit, static_argnames=('sac', 'deterministic'))
def policy(sac, params, obs, rng, deterministic=False):
    return sac.act(params, obs, None if deterministic else rng)
