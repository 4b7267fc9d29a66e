"""`train(config, dataset, workdir)`: the training loop with validation, checkpoints, exact resume and NaN stops."""

import dataclasses
import math
import os
import time

import jax
import numpy as np
from tqdm import tqdm

from mcplanner import configs, hardware, run_folder, sharding
from mcplanner.data import files, jumps
from mcplanner.data.sampler import GoalSampler, WindowSampler
from mcplanner.errors import UserError
from mcplanner.gctm.model import make_gctm
from mcplanner.gctm.time_grid import num_steps
from mcplanner.storage import read_json, write_json
from mcplanner.training import checkpoint
from mcplanner.training.components import critic_alongside, init_state, preconditioning_stats
from mcplanner.training.critic_loop import train_critic
from mcplanner.training.inverse_loop import train_inverse
from mcplanner.training.logger import process_logger
from mcplanner.training.update import step_grid, update, validation_losses


class NonFiniteLoss(UserError):
    pass


def _as_jax(batch):
    return {k: np.asarray(v) for k, v in vars(batch).items()}


def batch_rng(seed, step, stream):
    """The numpy RNG for one step's data: a pure function of (seed, step), so resumed runs see the same data."""
    return np.random.default_rng([seed, step, stream])


@dataclasses.dataclass
class TrainingData:
    """The samplers of one dataset: multi-stride windows (train and validation) and the critic's goal batches."""

    observations: np.ndarray
    actions: np.ndarray
    terminals: np.ndarray
    window_terminals: np.ndarray  # the episode ends the windows keep to (with train.split_at_jumps, also teleports)
    windows: WindowSampler
    val_windows: WindowSampler | None  # None: validation episodes too short for any window
    goals: GoalSampler
    obs_dim: int
    act_dim: int


def load_data(config, dataset, dataset_dir):
    train_arrays, val_arrays = files.load_pair(dataset, dataset_dir)
    # With train.split_at_jumps, windows end at the data's teleports as at episode ends (no change without them).
    cut = jumps.split if config.train.split_at_jumps else (lambda obs, terminals: terminals)
    h, strides = config.model.horizon, config.model.strides
    obs, act, term = train_arrays['observations'], train_arrays['actions'], train_arrays['terminals']
    window_term = cut(obs, term)
    windows = WindowSampler(obs, act, window_term, h, strides)
    try:
        v_obs, v_term = val_arrays['observations'], val_arrays['terminals']
        val = WindowSampler(v_obs, val_arrays['actions'], cut(v_obs, v_term), h, windows.strides, windows.normalizer)
    except ValueError:
        val = None
    goals = GoalSampler(obs, term, windows.normalizer, config.critic.discount)
    return TrainingData(obs, act, term, window_term, windows, val, goals, obs.shape[1], act.shape[1])


def _critic_phase(config, data, workdir, show_progress, mesh):
    normalizer = data.windows.normalizer
    return train_critic(config, data.observations, data.terminals, normalizer, workdir, show_progress, mesh)


def _inverse_phase(config, data, workdir, show_progress, mesh):
    return train_inverse(
        config,
        data.observations,
        data.actions,
        data.window_terminals,
        data.windows.normalizer,
        workdir,
        show_progress,
        mesh,
    )


def _phase_only(name, summary, config, dataset, workdir):
    """A phase trained alone (`--critic-only`, `--inverse-only`): its summary, with provenance, as
    RUN/<name>_summary_<steps>.json (which report.train_minutes adds to the run's minutes)."""
    summary.update(dataset=dataset, config=config.name, hardware=hardware.describe())
    write_json(os.path.join(workdir, f'{name}_summary_{summary[f"{name}_steps"]}.json'), summary)
    return summary


def _critic_only(config, dataset, workdir, data, show_progress, mesh):
    if not config.critic.enabled or critic_alongside(config):
        raise UserError('--critic-only needs critic.enabled true and critic.steps > 0 (e.g. --set critic.steps=20000)')
    return _phase_only('critic', _critic_phase(config, data, workdir, show_progress, mesh), config, dataset, workdir)


def _inverse_only(config, dataset, workdir, data, show_progress, mesh):
    """For a run whose actions are to be executed through an inverse model (planner.execute 'inverse') but that
    was trained without one."""
    return _phase_only('inverse', _inverse_phase(config, data, workdir, show_progress, mesh), config, dataset, workdir)


def _start(config, dataset, workdir, data, mngr, resume):
    """(preconditioning stats, resuming?) of a new run, or of the checkpointed run that --resume continues."""
    if resume and mngr.latest_step() is not None:  # the saved run's stats define its model
        saved, _ = checkpoint.restore_record(mngr)
        if saved['dataset'] != dataset:
            raise UserError(f'--resume: {workdir} holds a run on {saved["dataset"]}, not {dataset}')
        return saved['stats'], True
    if mngr.latest_step() is not None:
        raise UserError(f'{workdir} already has checkpoints; pass --resume to continue or choose another --workdir')
    rng = np.random.default_rng([config.train.seed, 12345])
    stats = preconditioning_stats(
        data.windows, config.model.prior_sigma, rng, endpoint_input=config.model.endpoint_input
    )
    return stats, False


def _record(config, dataset, dataset_dir, data, stats):
    """What a checkpoint carries besides the state: enough to rebuild the model and find the data again."""
    return {
        'config': config.to_dict(),
        'dataset': dataset,
        'obs_dim': int(data.obs_dim),
        'act_dim': int(data.act_dim),
        'strides': data.windows.strides,
        'normalizer': data.windows.normalizer.to_dict(),
        'stats': stats,
        # where the training file lives, so that planning can draw the run's routing files from it
        'dataset_dir': os.path.abspath(dataset_dir) if dataset_dir else None,
    }


def _minutes_before(workdir, resuming, start_step):
    """Training minutes of the calls before this one (RUN/train_clock.json), so that a call killed before its
    summary still counts; None (unknown) for a run resumed without a matching clock."""
    if not resuming:
        return 0.0
    clock = read_json(run_folder.path(workdir, run_folder.CLOCK))
    return clock['minutes'] if clock and clock['step'] == start_step else None


def train(
    config,
    dataset,
    workdir,
    dataset_dir=None,
    resume=False,
    show_progress=True,
    stop_after=None,
    tensorboard=False,
    critic_only=False,
    devices=0,
    inverse_only=False,
):
    """Trains MCPlanner (and its critic) on `dataset`; returns a summary dict. `stop_after` ends the run early
    after that many steps in this call (used to test resuming). `critic_only` runs the critic's own phase alone
    (into RUN/critic; for a run trained without one); `inverse_only` the inverse-dynamics model's (RUN/inverse).
    `devices`: how many devices share each batch (mcplanner/sharding.py; 0: all)."""
    configs.check_dataset(config, dataset)
    os.makedirs(workdir, exist_ok=True)
    mesh = sharding.make_mesh(devices)
    sharding.check_divisible(config.train.batch_size, mesh, 'train.batch_size')
    data = load_data(config, dataset, dataset_dir)
    if critic_only:
        return _critic_only(config, dataset, workdir, data, show_progress, mesh)
    if inverse_only:
        return _inverse_only(config, dataset, workdir, data, show_progress, mesh)
    mngr = checkpoint.manager(run_folder.path(workdir, run_folder.CHECKPOINTS), keep=config.train.keep_checkpoints)
    stats, resuming = _start(config, dataset, workdir, data, mngr, resume)
    start_step = int(mngr.latest_step()) if resuming else 0
    end = config.train.steps if stop_after is None else min(config.train.steps, start_step + stop_after)
    done = read_json(os.path.join(workdir, f'train_summary_{end}.json')) if start_step >= end else None
    if done is not None:  # --resume on a finished run: nothing to do, and its summary stays as it was
        return done
    phase_summary = {}
    if config.critic.enabled and not critic_alongside(config):
        phase_summary = _critic_phase(config, data, workdir, show_progress, mesh)
    if configs.executes_inverse(config):
        phase_summary.update(_inverse_phase(config, data, workdir, show_progress, mesh))
    gctm = make_gctm(config.model, data.obs_dim, data.obs_dim + data.act_dim, stats)
    state, tx = init_state(config, gctm, data.obs_dim, data.act_dim)
    if resuming:
        state, _, _ = checkpoint.restore(mngr, state, start_step)
    write_json(run_folder.path(workdir, run_folder.CONFIG), {**config.to_dict(), 'dataset': dataset})
    loop = _Loop(config, workdir, data, gctm, tx, mngr, _record(config, dataset, dataset_dir, data, stats), mesh)
    loop.minutes_before = _minutes_before(workdir, resuming, start_step)
    loop.phase_minutes = sum(phase_summary.get(f'{p}_minutes_this_call', 0.0) for p in ('critic', 'inverse'))
    t0 = time.time()
    loop.run(state, start_step, end, resume, tensorboard, show_progress, desc=f'train {dataset}')
    summary = {
        'dataset': dataset,
        'config': config.name,
        'steps': int(end),
        'resumed_from': int(start_step),
        'minutes_this_call': round((time.time() - t0) / 60 + loop.phase_minutes, 3),
        **phase_summary,
        'devices': mesh.size,
        'hardware': hardware.describe(),
    }
    if sharding.is_main_process():
        write_json(os.path.join(workdir, f'train_summary_{end}.json'), summary)
    return summary


class _Loop:
    """The GCTM's update loop: metrics windows, NaN checks before every checkpoint, the training clock. Batches
    are split over `mesh` and the state replicated on it (mcplanner/sharding.py)."""

    def __init__(self, config, workdir, data, gctm, tx, mngr, record, mesh):
        self.config, self.tc, self.workdir, self.data, self.mesh = config, config.train, workdir, data, mesh
        self.static = dict(gctm=gctm, train_config=config.train, act_dim=data.act_dim)
        self.tx, self.mngr, self.record = tx, mngr, record
        self.minutes_before, self.phase_minutes = 0.0, 0.0

    def run(self, state, start_step, end, resume, tensorboard, show_progress, desc):
        tc = self.tc
        logger = process_logger(
            run_folder.path(self.workdir, run_folder.METRICS),
            resume_step=start_step if resume else None,
            tensorboard_dir=run_folder.path(self.workdir, 'tb') if tensorboard else None,
        )
        self.last_good, self.t0 = start_step, time.time()
        window = {'t0': time.time(), 'steps': 0, 'sums': {}}
        bar = tqdm(
            total=tc.steps, initial=start_step, desc=desc, disable=not show_progress, unit='step', dynamic_ncols=True
        )
        state = sharding.replicate(state, self.mesh)
        for step in range(start_step, end):
            n = num_steps(step, tc.n0, tc.double_every, tc.n_max)
            wb, gb = self._batches(step)
            grid = step_grid(tc, n)
            state, metrics = update(state, wb, gb, grid, tx=self.tx, critic_config=self.config.critic, **self.static)
            window['steps'] += 1
            for k, v in metrics.items():
                window['sums'][k] = window['sums'].get(k, 0.0) + v
            done = step + 1
            log_now = done % tc.log_every == 0 or done == end
            if log_now or done % tc.ckpt_every == 0:  # never checkpoint a state whose losses were not checked
                host = self._checked_means(window, done)
            if log_now:
                self._log(logger, bar, state, host, window, done, end, n)
                window = {'t0': time.time(), 'steps': 0, 'sums': {}}
            if done % tc.ckpt_every == 0 or done == end:
                self._checkpoint(state, done)
            bar.update(1)
        bar.close()

    def _batches(self, step):
        """The step's window batch and, for a critic trained inside the update, its goal batch (else None), split
        over the mesh. Each comes from its own RNG stream, so either is the same with or without the other."""
        tc = self.tc
        wb = self.data.windows.sample(batch_rng(tc.seed, step, 0), tc.batch_size)
        if not critic_alongside(self.config):
            return sharding.split(_as_jax(wb), self.mesh), None
        gb = self.data.goals.sample(batch_rng(tc.seed, step, 1), tc.batch_size)
        return sharding.split(_as_jax(wb), self.mesh), sharding.split(_as_jax(gb), self.mesh)

    def _checked_means(self, window, done):
        host = {k: float(v) / window['steps'] for k, v in jax.device_get(window['sums']).items()}
        bad = sorted(k for k, v in host.items() if not math.isfinite(v))
        if bad:
            raise NonFiniteLoss(
                f'non-finite {", ".join(bad)} between steps {done - window["steps"]} and {done}; stopped. '
                f'The last good checkpoint (step {self.last_good}) is kept in {self.workdir}/checkpoints; lower '
                f'train.lr_base or check the data, then rerun with --resume.'
            )
        return host

    def _log(self, logger, bar, state, host, window, done, end, n):
        tc = self.tc
        host['time/steps_per_s'] = window['steps'] / max(time.time() - window['t0'], 1e-9)
        host['train/lr'] = tc.lr_base / (128.0 / tc.batch_size)
        host['train/grid_n'] = n
        if self.data.val_windows is not None and (done % tc.val_every == 0 or done == end):
            vb = self.data.val_windows.sample(np.random.default_rng([tc.seed, 999]), tc.batch_size)
            vb = sharding.split(_as_jax(vb), self.mesh)
            val = validation_losses(state, vb, jax.random.PRNGKey(999), step_grid(tc, n), **self.static)
            host.update({k: float(v) for k, v in val.items()})
        logger.log(done, host)
        bar.set_postfix(loss=f'{host["train/loss"]:.4f}', sps=f'{host["time/steps_per_s"]:.1f}')

    def _checkpoint(self, state, done):
        checkpoint.save(self.mngr, done, state, self.record)
        self.last_good = done
        if self.minutes_before is not None and sharding.is_main_process():
            minutes = self.minutes_before + self.phase_minutes + (time.time() - self.t0) / 60
            write_json(run_folder.path(self.workdir, run_folder.CLOCK), {'step': done, 'minutes': round(minutes, 3)})
