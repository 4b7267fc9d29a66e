"""`train(config, dataset, workdir)`: the training loop with validation, checkpoints, exact resume and NaN stops."""

import math
import os
import time

import jax
import numpy as np
from tqdm import tqdm

from mcplanner import hardware
from mcplanner.data import files, jumps, step_pairs, support, waypoints
from mcplanner.data.sampler import GoalSampler, WindowSampler
from mcplanner.errors import UserError
from mcplanner.gctm.model import make_gctm
from mcplanner.gctm.time_grid import num_steps
from mcplanner.storage import read_json, write_json
from mcplanner.training import checkpoint
from mcplanner.training.components import critic_alongside, init_state, preconditioning_stats
from mcplanner.training.critic_loop import train_critic
from mcplanner.training.logger import MetricsLogger
from mcplanner.training.update import update, validation_losses


class NonFiniteLoss(UserError):
    pass


def _as_jax(batch):
    return {k: np.asarray(v) for k, v in vars(batch).items()}


def batch_rng(seed, step, stream):
    """The numpy RNG for one step's data: a pure function of (seed, step), so resumed runs see the same data."""
    return np.random.default_rng([seed, step, stream])


CLOCK = 'train_clock.json'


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
):
    """Trains MCPlanner (and its critic) on `dataset`; returns a summary dict. `stop_after` ends the run early
    after that many steps in this call (used to test resuming). `critic_only` runs the critic's own phase alone
    (into RUN/critic; for a run trained without one)."""
    tc = config.train
    os.makedirs(workdir, exist_ok=True)
    train_arrays, val_arrays = files.load_pair(dataset, dataset_dir)
    # With train.split_at_jumps, windows end at the data's teleports as at episode ends (no change without them).
    cut = jumps.split if tc.split_at_jumps else (lambda obs, terminals: terminals)
    sampler = WindowSampler(
        train_arrays['observations'],
        train_arrays['actions'],
        cut(train_arrays['observations'], train_arrays['terminals']),
        config.model.horizon,
        config.model.strides,
    )
    normalizer = sampler.normalizer
    if waypoints.load(workdir) is None:  # drawn once per run; planning routes far goals through them
        waypoints.save(workdir, waypoints.draw(train_arrays['observations'], waypoints.COUNT, config.train.seed))
    if step_pairs.load(workdir) is None:  # for the critic's step calibration (control/step_scale.py)
        step_pairs.save(
            workdir, step_pairs.draw(train_arrays['observations'], train_arrays['terminals'], seed=config.train.seed)
        )
    if jumps.load(workdir) is None:  # the data's teleporters whose exits vary, for planner.avoid_jumps
        jumps.save(workdir, *jumps.of(train_arrays['observations'], train_arrays['terminals']))
    if support.load(workdir) is None:  # the cells the data visited, for planner.line_of_sight
        support.save(workdir, *support.grid(train_arrays['observations']))
    try:
        val_sampler = WindowSampler(
            val_arrays['observations'],
            val_arrays['actions'],
            cut(val_arrays['observations'], val_arrays['terminals']),
            config.model.horizon,
            sampler.strides,
            normalizer,
        )
    except ValueError:
        val_sampler = None  # validation episodes too short for any window: no val losses
    goals = GoalSampler(train_arrays['observations'], train_arrays['terminals'], normalizer, config.critic.discount)
    obs_dim, act_dim = train_arrays['observations'].shape[1], train_arrays['actions'].shape[1]
    if critic_only:
        if not config.critic.enabled or critic_alongside(config):
            raise UserError(
                '--critic-only needs critic.enabled true and critic.steps > 0 (e.g. --set critic.steps=20000)'
            )
        summary = train_critic(
            config, train_arrays['observations'], train_arrays['terminals'], normalizer, workdir, show_progress
        )
        summary.update(dataset=dataset, config=config.name, hardware=hardware.describe())
        write_json(os.path.join(workdir, f'critic_summary_{summary["critic_steps"]}.json'), summary)
        return summary

    mngr = checkpoint.manager(os.path.join(workdir, 'checkpoints'), keep=tc.keep_checkpoints)
    resuming = resume and mngr.latest_step() is not None
    if resuming:  # the saved run's stats define its model: read them instead of estimating them again
        saved, _ = checkpoint.restore_record(mngr)
        if saved['dataset'] != dataset:
            raise UserError(f'--resume: {workdir} holds a run on {saved["dataset"]}, not {dataset}')
        stats = saved['stats']
    elif mngr.latest_step() is not None:
        raise UserError(f'{workdir} already has checkpoints; pass --resume to continue or choose another --workdir')
    else:
        stats = preconditioning_stats(sampler, config.model.prior_sigma, np.random.default_rng([tc.seed, 12345]))
    critic_summary = {}
    if config.critic.enabled and not critic_alongside(config):
        critic_summary = train_critic(
            config, train_arrays['observations'], train_arrays['terminals'], normalizer, workdir, show_progress
        )
    record = {
        'config': config.to_dict(),
        'dataset': dataset,
        'obs_dim': int(obs_dim),
        'act_dim': int(act_dim),
        'strides': sampler.strides,
        'normalizer': normalizer.to_dict(),
        'stats': stats,
        # where the training file lives, so that planning finds it again for the run's routing files
        'dataset_dir': os.path.abspath(dataset_dir) if dataset_dir else None,
    }
    gctm = make_gctm(config.model, obs_dim, obs_dim + act_dim, stats)
    state, tx = init_state(config, gctm, obs_dim, act_dim)
    start_step = 0
    if resuming:
        state, _, start_step = checkpoint.restore(mngr, state, None)
    write_json(os.path.join(workdir, 'config.json'), {**config.to_dict(), 'dataset': dataset})
    logger = MetricsLogger(
        os.path.join(workdir, 'metrics.csv'),
        resume_step=start_step if resume else None,
        tensorboard_dir=os.path.join(workdir, 'tb') if tensorboard else None,
    )

    # RUN/train_clock.json: the run's training minutes up to its latest checkpoint, so that a call killed
    # before its summary (a session's end) still counts. Unknown (None) for a run resumed without one.
    clock = read_json(os.path.join(workdir, CLOCK)) if resuming else None
    minutes_before = 0.0 if not resuming else (clock['minutes'] if clock and clock['step'] == start_step else None)
    critic_minutes = critic_summary.get('critic_minutes_this_call', 0.0)

    static = dict(gctm=gctm, train_config=tc, act_dim=act_dim)
    last_good = start_step
    end = tc.steps if stop_after is None else min(tc.steps, start_step + stop_after)
    t0, window_t0, window_steps = time.time(), time.time(), 0
    metrics_sum = {}
    bar = tqdm(
        total=tc.steps,
        initial=start_step,
        desc=f'train {dataset}',
        disable=not show_progress,
        unit='step',
        dynamic_ncols=True,
    )
    for step in range(start_step, end):
        n = num_steps(step, tc.n0, tc.double_every, tc.n_max)
        wb = sampler.sample(batch_rng(tc.seed, step, 0), tc.batch_size, tc.arrive_prob)
        gb = goals.sample(batch_rng(tc.seed, step, 1), tc.batch_size)
        state, metrics = update(state, _as_jax(wb), _as_jax(gb), tx=tx, critic_config=config.critic, n=n, **static)
        window_steps += 1
        for k, v in metrics.items():
            metrics_sum[k] = metrics_sum.get(k, 0.0) + v
        done = step + 1
        log_now = done % tc.log_every == 0 or done == end
        if log_now or done % tc.ckpt_every == 0:  # never checkpoint a state whose losses were not checked
            host = {k: float(v) / window_steps for k, v in jax.device_get(metrics_sum).items()}
            if not all(math.isfinite(v) for v in host.values()):
                bad = sorted(k for k, v in host.items() if not math.isfinite(v))
                raise NonFiniteLoss(
                    f'non-finite {", ".join(bad)} between steps {done - window_steps} and {done}; stopped. '
                    f'The last good checkpoint (step {last_good}) is kept in {workdir}/checkpoints; lower '
                    f'train.lr_base or check the data, then rerun with --resume.'
                )
        if log_now:
            elapsed = time.time() - window_t0
            host['time/steps_per_s'] = window_steps / max(elapsed, 1e-9)
            host['train/lr'] = tc.lr_base / (128.0 / tc.batch_size)
            host['train/grid_n'] = n
            if val_sampler is not None and (done % tc.val_every == 0 or done == end):
                vb = val_sampler.sample(np.random.default_rng([tc.seed, 999]), tc.batch_size)
                val = validation_losses(state, _as_jax(vb), jax.random.PRNGKey(999), n=n, **static)
                host.update({k: float(v) for k, v in val.items()})
            logger.log(done, host)
            bar.set_postfix(loss=f'{host["train/loss"]:.4f}', sps=f'{host["time/steps_per_s"]:.1f}')
            metrics_sum, window_t0, window_steps = {}, time.time(), 0
        if done % tc.ckpt_every == 0 or done == end:
            checkpoint.save(mngr, done, state, record)
            last_good = done
            if minutes_before is not None:
                minutes = minutes_before + critic_minutes + (time.time() - t0) / 60
                write_json(os.path.join(workdir, CLOCK), {'step': done, 'minutes': round(minutes, 3)})
        bar.update(1)
    bar.close()
    minutes = (time.time() - t0) / 60
    summary = {
        'dataset': dataset,
        'config': config.name,
        'steps': int(end),
        'resumed_from': int(start_step),
        'minutes_this_call': round(minutes + critic_summary.get('critic_minutes_this_call', 0.0), 3),
        **critic_summary,
        'hardware': hardware.describe(),
    }
    write_json(os.path.join(workdir, f'train_summary_{end}.json'), summary)
    return summary
