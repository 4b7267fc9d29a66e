"""Build the model, optimizer and initial state from a config; load a trained run for planning."""

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from mcplanner import configs, run_folder
from mcplanner.data.normalizer import Normalizer
from mcplanner.gctm.model import make_gctm
from mcplanner.gctm.prior import linear_prior
from mcplanner.training import checkpoint, critic_loop, critic_update, inverse_loop
from mcplanner.training.update import TrainState, make_optimizer


def preconditioning_stats(sampler, prior_sigma, rng, windows_per_stride=2048, endpoint_input=True):
    """Per stride and channel: Var(x0 - line), Var(x1 - line), Cov(x0 - line, x1 - line) over normalized
    training windows, where line is the prior without its latent (zero without endpoint_input; gctm/model.py)."""
    rows = {'var0': [], 'var1': [], 'cov01': []}
    for k in sampler.strides:
        wb = sampler.sample_at_stride(rng, k, windows_per_stride)
        x0 = np.concatenate([wb.states, wb.actions], -1)
        line = np.asarray(linear_prior(jnp.asarray(wb.start), jnp.asarray(wb.goal), x0.shape[1], wb.actions.shape[-1]))
        line = line if endpoint_input else np.zeros_like(line)
        r0 = (x0 - line).reshape(-1, x0.shape[-1])
        r1 = prior_sigma * rng.standard_normal(r0.shape)
        rows['var0'].append(r0.var(0).tolist())
        rows['var1'].append(r1.var(0).tolist())
        rows['cov01'].append(np.mean((r0 - r0.mean(0)) * (r1 - r1.mean(0)), 0).tolist())
    return {'strides': list(sampler.strides), **rows}


def critic_alongside(config):
    """True where the critic trains inside the GCTM update (critic.steps 0); otherwise it has its own phase."""
    return config.critic.enabled and config.critic.steps == 0


# Jitted with the model and optimizer static: one compiled program (cached per model in a process), not
# hundreds of small eager ones that a fresh process would compile one by one.
@functools.partial(jax.jit, static_argnums=(0, 1, 3))
def _initial_params(gctm, tx, rng, horizon):
    params = gctm.init(rng, horizon)
    return params, tx.init(params)


def init_state(config, gctm, obs_dim, act_dim):
    rng = jax.random.PRNGKey(config.train.seed)
    rng, k_net, k_critic = jax.random.split(rng, 3)
    tx = make_optimizer(config.train)
    params, opt_state = _initial_params(gctm, tx, k_net, config.model.horizon)
    critic = critic_update.create(k_critic, obs_dim, config.critic) if critic_alongside(config) else None
    state = TrainState(params, params, opt_state, jnp.zeros((), jnp.int32), rng, critic)
    return state, tx


@dataclasses.dataclass(frozen=True)
class TrainedModel:
    """What planning needs from a run: the EMA GCTM, the critic, the normalizer and the config."""

    config: configs.Config
    gctm: object
    params: dict
    critic_net: object
    critic_params: dict
    normalizer: Normalizer
    dataset: str
    obs_dim: int
    act_dim: int
    step: int
    strides: tuple = ()  # the strides it was trained on (a stitch dataset's short episodes allow fewer)
    workdir: str = ''
    dataset_dir: str | None = None  # the --dataset-dir it was trained from (None: the default folder)
    inverse_net: object | None = None  # a state-only baseline's inverse dynamics (RUN/inverse)
    inverse_params: dict | None = None


def load_coarse_run(config):
    """The TrainedModel of `config`'s planner.coarse_run (MCPlanner-2's coarse-level model), or None."""
    return load_trained(config.planner.coarse_run) if config.planner.coarse_run else None


def load_trained(workdir, step=None):
    mngr = checkpoint.manager(run_folder.path(workdir, run_folder.CHECKPOINTS), read_only=True)
    if mngr.latest_step() is None:
        from mcplanner.errors import UserError

        raise UserError(
            f'no checkpoint under {workdir}/checkpoints; train one with `mcplanner train DATASET --workdir {workdir}`'
        )
    record, step = checkpoint.restore_record(mngr, step)
    config = configs.from_dict(record['config'])
    gctm = make_gctm(config.model, record['obs_dim'], record['obs_dim'] + record['act_dim'], record['stats'])
    like, _ = init_state(config, gctm, record['obs_dim'], record['act_dim'])
    state, _, _ = checkpoint.restore(mngr, like, step)
    normalizer = Normalizer.from_dict(record['normalizer'])
    # A critic trained in its own phase (RUN/critic) is preferred to one trained inside the GCTM update.
    separate = critic_loop.load_critic(workdir, normalizer)
    if separate is not None:
        critic_net, critic_params = separate
    elif state.critic is not None:
        critic_net, critic_params = state.critic.net, state.critic.params
    else:
        critic_net, critic_params = None, None
    inverse_net, inverse_params = inverse_loop.load_inverse(workdir) or (None, None)
    if config.model.state_only and inverse_net is None:
        from mcplanner.errors import UserError

        raise UserError(f'{workdir} is a state-only run without RUN/inverse; resume its training with --resume')
    return TrainedModel(
        config=config,
        gctm=gctm,
        params=state.ema_params,
        critic_net=critic_net,
        critic_params=critic_params,
        normalizer=normalizer,
        dataset=record['dataset'],
        obs_dim=record['obs_dim'],
        act_dim=record['act_dim'],
        step=int(step),
        strides=tuple(int(k) for k in record.get('strides', config.model.strides)),
        workdir=str(workdir),
        dataset_dir=record.get('dataset_dir'),
        inverse_net=inverse_net,
        inverse_params=inverse_params,
    )
