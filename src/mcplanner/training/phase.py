"""A small network's own training phase (the critic's, the inverse-dynamics model's): `steps` updates in jitted
scans of CHUNK, each chunk's metrics logged and its state checkpointed, so a killed phase resumes at its last
chunk. Resuming is exact when every chunk's batches are a pure function of (seed, step)."""

import dataclasses
import functools
import math
import os
import time

import jax
import numpy as np
from tqdm import tqdm

from mcplanner import sharding
from mcplanner.errors import UserError
from mcplanner.training import checkpoint
from mcplanner.training.logger import process_logger

CHUNK = 250  # updates per jitted scan (one host round trip, one progress-bar tick)


@dataclasses.dataclass(frozen=True)
class Phase:
    name: str  # 'critic', 'inverse': the progress bar's and the errors' word
    folder: str  # its checkpoint folder
    metrics_path: str  # its metrics CSV
    steps: int
    batch_size: int
    loss_key: str  # the metric shown on the progress bar
    config_key: str  # the config section, for the error message's fix


@functools.cache
def _scan_fn(step, config):
    """One jitted scan of `step(state, batch, config)` over stacked batches, metrics averaged over the chunk."""

    def run(state, batches):
        state, metrics = jax.lax.scan(lambda s, b: step(s, b, config), state, batches)
        return state, jax.tree.map(lambda m: m.mean(), metrics)

    return jax.jit(run)


def stacked_batches(sampler, seed, stream, first_step, count, batch_size):
    """[count, B, ...] batches of `sampler` (its .sample(rng, B) gives a dataclass of arrays); batch k is drawn
    from the RNG of (seed, first_step + k, stream), so a resumed phase draws what an uninterrupted one would."""
    rngs = (np.random.default_rng([seed, first_step + k, stream]) for k in range(count))
    parts = [vars(sampler.sample(rng, batch_size)) for rng in rngs]
    return {key: np.stack([p[key] for p in parts]) for key in parts[0]}


def run(phase, mngr, state, start, step, config, batches, record, show_progress=True, mesh=None):
    """Updates start .. phase.steps of `state` by `step(state, batch, config)`; batches = (sampler, seed, stream)
    draw each chunk (stacked_batches). Returns (state, the minutes of this call). With a `mesh` each batch is
    split over its devices and the state replicated."""
    sampler, seed, stream = batches
    mesh = mesh or sharding.make_mesh(1)
    sharding.check_divisible(phase.batch_size, mesh, f'{phase.config_key}.batch_size')
    state = sharding.replicate(state, mesh)
    scan = _scan_fn(step, config)
    logger = process_logger(phase.metrics_path, resume_step=start)
    t0 = time.time()
    bar = tqdm(total=phase.steps, initial=start, desc=f'train {phase.name}', unit='step', disable=not show_progress)
    done = start
    while done < phase.steps:
        count = min(CHUNK, phase.steps - done)
        chunk = stacked_batches(sampler, seed, stream, done, count, phase.batch_size)
        chunk = sharding.split(chunk, mesh, axis=1)
        tc = time.time()
        state, metrics = scan(state, chunk)
        host = {k: float(v) for k, v in jax.device_get(metrics).items()}
        if not all(math.isfinite(v) for v in host.values()):
            raise UserError(
                f'non-finite {phase.name} loss between steps {done} and {done + count}; stopped. The last good '
                f'checkpoint (step {done}) is kept in {phase.folder}; lower {phase.config_key}.lr and rerun.'
            )
        done += count
        host['time/steps_per_s'] = count / max(time.time() - tc, 1e-9)
        logger.log(done, host)
        checkpoint.save(mngr, done, state, record)
        bar.update(count)
        bar.set_postfix(loss=f'{host[phase.loss_key]:.3f}')
    bar.close()
    return state, (time.time() - t0) / 60


def train(phase, state, step, config, batches, record, show_progress=True, mesh=None, check=None):
    """Trains, resumes or (finished) skips the phase in phase.folder from the fresh `state`: `check(mngr)`, where
    given, vets a saved checkpoint before it is restored; batches() -> (sampler, seed, stream), built only when
    there is work left. Returns (the steps done, the minutes of this call)."""
    mngr = checkpoint.manager(phase.folder, keep=1)
    start = 0
    if mngr.latest_step() is not None:
        if check is not None:
            check(mngr)
        state, _, start = checkpoint.restore(mngr, state)
    if start >= phase.steps:
        return int(start), 0.0
    _, minutes = run(phase, mngr, state, start, step, config, batches(), record, show_progress, mesh)
    return int(phase.steps), minutes


def saved(folder):
    """(read-only manager, record) of a phase's latest checkpoint in `folder`, or None where it has none."""
    if not os.path.isdir(folder):
        return None
    mngr = checkpoint.manager(folder, read_only=True)
    if mngr.latest_step() is None:
        return None
    return mngr, checkpoint.restore_record(mngr)[0]
