"""The critic's own training phase: `critic.steps` expectile updates at `critic.batch_size`, in jitted scans.

Trained beside the GCTM at the GCTM's batch (64), the critic sees too few goals to learn the walls: after 12k
updates it ranked goals no better than the straight-line distance (docs/DESIGN.md). An MLP update at batch 1024
costs a few ms, so its own phase buys 16x the data per step for a fraction of the GCTM's time. It lives in its
own checkpoint folder, RUN/critic, so it can be (re)trained for an existing run (`mcplanner train --critic-only`).
Resuming is exact: every chunk's batches are a pure function of (seed, step) (training/phase.py).
"""

import jax
import numpy as np

from mcplanner import run_folder
from mcplanner.data.normalizer import Normalizer
from mcplanner.data.sampler import GoalSampler
from mcplanner.errors import UserError
from mcplanner.training import checkpoint, critic_update, phase


def critic_dir(workdir):
    return run_folder.path(workdir, run_folder.CRITIC)


def _saved_config(mngr):
    """The CriticConfig a critic checkpoint was trained with (keys of older versions dropped)."""
    from mcplanner import configs

    record, _ = checkpoint.restore_record(mngr)
    return configs.from_dict({'critic': record['critic_config']}).critic


def train_critic(config, observations, terminals, normalizer, workdir, show_progress=True, mesh=None):
    """Trains (or resumes, or skips when finished) the critic of `workdir`; returns a summary dict. With a
    `mesh` (mcplanner/sharding.py) each batch is split over its devices and the state replicated."""
    cc, seed = config.critic, config.train.seed
    record = {'critic_config': config.to_dict()['critic'], 'normalizer': normalizer.to_dict(), 'seed': seed}
    state = critic_update.create(jax.random.PRNGKey(seed + 1), observations.shape[1], cc)

    def check(mngr):
        saved = _saved_config(mngr)
        for key in ('hidden', 'position_freqs'):
            if getattr(saved, key) != getattr(cc, key):
                raise UserError(
                    f'{critic_dir(workdir)} holds a critic with {key} {getattr(saved, key)}, the config asks for '
                    f'{getattr(cc, key)}; delete that folder to retrain it, or pass --set critic.{key}=...'
                )

    spec = phase.Phase(
        name='critic',
        folder=critic_dir(workdir),
        metrics_path=run_folder.path(workdir, run_folder.CRITIC_METRICS),
        steps=cc.steps,
        batch_size=cc.batch_size,
        loss_key='critic/value_loss',
        config_key='critic',
    )
    # stream 7: as the GCTM loop's goal batches
    batches = lambda: (GoalSampler(observations, terminals, normalizer, cc.discount), seed, 7)  # noqa: E731
    steps, minutes = phase.train(spec, state, critic_update.step, cc, batches, record, show_progress, mesh, check)
    return {'critic_steps': steps, 'critic_minutes_this_call': round(minutes, 3)}


def load_critic(workdir, normalizer):
    """(net, params) of RUN/critic, or None where the run has no separately trained critic."""
    found = phase.saved(critic_dir(workdir))
    if found is None:
        return None
    mngr, record = found
    saved = Normalizer.from_dict(record['normalizer'])
    if not np.allclose(saved.obs_mean, normalizer.obs_mean) or not np.allclose(saved.obs_std, normalizer.obs_std):
        raise UserError(f'{critic_dir(workdir)} was trained with another normalizer than the run; retrain it')
    like = critic_update.create(jax.random.PRNGKey(0), len(saved.obs_mean), _saved_config(mngr))
    state, _, _ = checkpoint.restore(mngr, like)
    return state.net, state.params
