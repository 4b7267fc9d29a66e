"""The inverse-dynamics model's own training phase (methods/inverse_dynamics.py), for the state-only baselines:
`inverse.steps` regression updates at `inverse.batch_size` into RUN/inverse, after the critic's phase and before
the trajectory model's. Resuming is exact: every chunk's batches are a pure function of (seed, step)."""

import jax

from mcplanner import run_folder
from mcplanner.data.sampler import PairSampler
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
    steps, minutes = phase.train(spec, state, inverse_dynamics.step, ic, batches, record, show_progress, mesh)
    return {'inverse_steps': steps, 'inverse_minutes_this_call': round(minutes, 3)}


def load_inverse(workdir):
    """(net, params) of RUN/inverse, or None where the run has none."""
    found = phase.saved(inverse_dir(workdir))
    if found is None:
        return None
    from mcplanner import configs

    mngr, record = found
    saved = configs.from_dict({'inverse': record['inverse_config']})
    state, _, _ = checkpoint.restore(mngr, _fresh(saved, record['obs_dim'], record['act_dim']))
    return state.net, state.params
