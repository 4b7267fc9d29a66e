"""The critic's own training phase: `critic.steps` expectile updates at `critic.batch_size`, in jitted scans.

Trained beside the GCTM at the GCTM's batch (64), the critic sees too few goals to learn the walls: after 12k
updates it ranked goals no better than the straight-line distance (docs/DESIGN.md). An MLP update at batch 1024
costs a few ms, so its own phase buys 16x the data per step for a fraction of the GCTM's time. It lives in its
own checkpoint folder, RUN/critic, so it can be (re)trained for an existing run (`mcplanner train --critic-only`).
Resuming is exact: every chunk's batches are a pure function of (seed, step).
"""

import functools
import math
import os
import time

import jax
import numpy as np
from tqdm import tqdm

from mcplanner import run_folder, sharding
from mcplanner.data.normalizer import Normalizer
from mcplanner.data.sampler import GoalSampler
from mcplanner.errors import UserError
from mcplanner.training import checkpoint, critic_update
from mcplanner.training.logger import process_logger

CHUNK = 250  # updates per jitted scan (one host round trip, one progress-bar tick)


def critic_dir(workdir):
    return run_folder.path(workdir, run_folder.CRITIC)


def _saved_config(mngr):
    """The CriticConfig a critic checkpoint was trained with (keys of older versions dropped)."""
    from mcplanner import configs

    record, _ = checkpoint.restore_record(mngr)
    return configs.from_dict({'critic': record['critic_config']}).critic


def _stacked_batches(goals, seed, first_step, count, batch_size):
    """[count, B, ...] goal batches; batch k is drawn from the RNG of (seed, first_step + k), as the GCTM loop's."""
    parts = [vars(goals.sample(np.random.default_rng([seed, first_step + k, 7]), batch_size)) for k in range(count)]
    return {key: np.stack([p[key] for p in parts]) for key in parts[0]}


@functools.cache
def _scan_fn(critic_config):
    def run(state, batches):
        def body(s, b):
            return critic_update.step(s, b, critic_config)

        state, metrics = jax.lax.scan(body, state, batches)
        return state, jax.tree.map(lambda m: m.mean(), metrics)

    return jax.jit(run)


def train_critic(config, observations, terminals, normalizer, workdir, show_progress=True, mesh=None):
    """Trains (or resumes, or skips when finished) the critic of `workdir`; returns a summary dict. With a
    `mesh` (mcplanner/sharding.py) each batch is split over its devices and the state replicated."""
    cc, seed = config.critic, config.train.seed
    mngr = checkpoint.manager(critic_dir(workdir), keep=1)
    record = {'critic_config': config.to_dict()['critic'], 'normalizer': normalizer.to_dict(), 'seed': seed}
    state = critic_update.create(jax.random.PRNGKey(seed + 1), observations.shape[1], cc)
    start = 0
    if mngr.latest_step() is not None:
        saved = _saved_config(mngr)
        for key in ('hidden', 'position_freqs'):
            if getattr(saved, key) != getattr(cc, key):
                raise UserError(
                    f'{critic_dir(workdir)} holds a critic with {key} {getattr(saved, key)}, the config asks for '
                    f'{getattr(cc, key)}; delete that folder to retrain it, or pass --set critic.{key}=...'
                )
        state, _, start = checkpoint.restore(mngr, state)
    if start >= cc.steps:
        return {'critic_steps': int(start), 'critic_minutes_this_call': 0.0}
    mesh = mesh or sharding.make_mesh(1)
    sharding.check_divisible(cc.batch_size, mesh, 'critic.batch_size')
    state = sharding.replicate(state, mesh)
    goals = GoalSampler(observations, terminals, normalizer, cc.discount)
    scan = _scan_fn(cc)
    logger = process_logger(run_folder.path(workdir, run_folder.CRITIC_METRICS), resume_step=start)
    t0 = time.time()
    bar = tqdm(total=cc.steps, initial=start, desc='train critic', unit='step', disable=not show_progress)
    step = start
    while step < cc.steps:
        count = min(CHUNK, cc.steps - step)
        batches = sharding.split(_stacked_batches(goals, seed, step, count, cc.batch_size), mesh, axis=1)
        tc = time.time()
        state, metrics = scan(state, batches)
        host = {k: float(v) for k, v in jax.device_get(metrics).items()}
        if not all(math.isfinite(v) for v in host.values()):
            raise UserError(
                f'non-finite critic loss between steps {step} and {step + count}; stopped. The last good critic '
                f'checkpoint (step {step}) is kept in {critic_dir(workdir)}; lower critic.lr and rerun.'
            )
        step += count
        host['time/steps_per_s'] = count / max(time.time() - tc, 1e-9)
        logger.log(step, host)
        checkpoint.save(mngr, step, state, record)
        bar.update(count)
        bar.set_postfix(loss=f'{host["critic/value_loss"]:.3f}')
    bar.close()
    return {'critic_steps': int(step), 'critic_minutes_this_call': round((time.time() - t0) / 60, 3)}


def load_critic(workdir, normalizer):
    """(net, params) of RUN/critic, or None where the run has no separately trained critic."""
    if not os.path.isdir(critic_dir(workdir)):
        return None
    mngr = checkpoint.manager(critic_dir(workdir), read_only=True)
    if mngr.latest_step() is None:
        return None
    record, _ = checkpoint.restore_record(mngr)
    saved = Normalizer.from_dict(record['normalizer'])
    if not np.allclose(saved.obs_mean, normalizer.obs_mean) or not np.allclose(saved.obs_std, normalizer.obs_std):
        raise UserError(f'{critic_dir(workdir)} was trained with another normalizer than the run; retrain it')
    like = critic_update.create(jax.random.PRNGKey(0), len(saved.obs_mean), _saved_config(mngr))
    state, _, _ = checkpoint.restore(mngr, like)
    return state.net, state.params
