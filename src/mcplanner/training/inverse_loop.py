"""The inverse-dynamics model's own training phase (methods/inverse_dynamics.py), for the state-only baselines:
`inverse.steps` regression updates at `inverse.batch_size` into RUN/inverse, after the critic's phase and before
the trajectory model's. Resuming is exact: every chunk's batches are a pure function of (seed, step)."""

import functools

import jax

from mcplanner import configs, run_folder
from mcplanner.data.sampler import PairSampler
from mcplanner.errors import UserError
from mcplanner.methods import inverse_dynamics
from mcplanner.training import checkpoint, phase


def inverse_dir(workdir):
    return run_folder.path(workdir, run_folder.INVERSE)


def _fresh(config, obs_dim, act_dim):
    return inverse_dynamics.create(jax.random.PRNGKey(config.train.seed + 2), obs_dim, act_dim, config.inverse)


def train_inverse(config, observations, actions, terminals, normalizer, workdir, show_progress=True, mesh=None):
    """Trains (or resumes, or skips when finished) the inverse-dynamics model of `workdir`; a summary dict."""
    ic, seed = config.inverse, config.train.seed
    record = {'inverse_config': config.to_dict()['inverse'], 'obs_dim': int(observations.shape[1])}
    record['act_dim'] = int(actions.shape[1])
    state = _fresh(config, observations.shape[1], actions.shape[1])
    spec = phase.Phase(
        name='inverse dynamics',
        folder=inverse_dir(workdir),
        metrics_path=run_folder.path(workdir, run_folder.INVERSE_METRICS),
        steps=ic.steps,
        batch_size=ic.batch_size,
        loss_key='inverse/loss',
        config_key='inverse',
    )
    batches = lambda: (PairSampler(observations, actions, terminals, normalizer, ic.max_gap), seed, 11)  # noqa: E731
    check = functools.partial(_check_saved, inverse_dir(workdir), ic)
    steps, minutes = phase.train(spec, state, inverse_dynamics.step, ic, batches, record, show_progress, mesh, check)
    return {'inverse_steps': steps, 'inverse_minutes_this_call': round(minutes, 3)}


# What the model computes; steps may grow (a resumed phase trains on), lr and batch_size shape only its updates.
_FIXED = ('hidden', 'max_gap', 'xy_target')


def _check_saved(folder, wanted, mngr):
    """UserError where the inverse model kept in `folder` computes another function than `wanted` (an
    InverseConfig) asks for."""
    saved = configs.from_dict({'inverse': checkpoint.restore_record(mngr)[0]['inverse_config']}).inverse
    differ = [k for k in _FIXED if getattr(saved, k) != getattr(wanted, k)]
    if differ:
        have = ', '.join(f'{k} {getattr(saved, k)}' for k in differ)
        ask = ' '.join(f'inverse.{k}={getattr(wanted, k)}' for k in differ)
        raise UserError(
            f'{folder} holds an inverse model with {have}; the config asks for {ask}. Delete that folder to train '
            'a new one, or train into another --workdir'
        )


def load_inverse(workdir):
    """(net, params) of RUN/inverse, or None where the run has none."""
    found = phase.saved(inverse_dir(workdir))
    if found is None:
        return None
    mngr, record = found
    saved = configs.from_dict({'inverse': record['inverse_config']})
    state, _, _ = checkpoint.restore(mngr, _fresh(saved, record['obs_dim'], record['act_dim']))
    return state.net, state.params
