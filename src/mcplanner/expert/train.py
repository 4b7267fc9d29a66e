"""`mcplanner expert train ant`: SAC on the directional ant, with Orbax checkpoints, resume, a CSV of episode
returns and a progress bar.

Each block of `update_every` environment steps is followed by as many SAC updates in one jitted scan (one
update per environment step, as in SAC, with one dispatch per block). A checkpoint holds the SAC state, the
replay buffer and the step; on resume the episode in progress restarts from a reset (an env's simulator state
is not part of the checkpoint), everything else continues where it stopped.
"""

import dataclasses
import os
import time

import jax
import numpy as np
import orbax.checkpoint as ocp
from tqdm import tqdm

from mcplanner import hardware
from mcplanner.errors import UserError
from mcplanner.expert.envs import make_directional_ant
from mcplanner.expert.replay import ReplayBuffer
from mcplanner.expert.sac import SAC, SACConfig, policy, update_many
from mcplanner.storage import write_json
from mcplanner.training import checkpoint
from mcplanner.training.logger import MetricsLogger, read_csv


@dataclasses.dataclass(frozen=True)
class ExpertConfig:
    steps: int = 400_000  # OGBench's ant expert: 400k environment steps
    start_steps: int = 5000  # uniform random actions first
    update_every: int = 16
    reward_scale: float = 20.0  # 1 / dt: the reward becomes the speed along the direction (m/s), O(1) for SAC
    checkpoint_every: int = 25_600  # a multiple of update_every
    buffer_size: int = 1_000_000
    seed: int = 0
    sac: SACConfig = SACConfig()


def _manager(workdir, read_only=False):
    return checkpoint.manager(os.path.join(workdir, 'checkpoints'), keep=2, read_only=read_only)


def _record(config, obs_dim, act_dim, env_id):
    cfg = dataclasses.asdict(config)
    return {'config': cfg, 'obs_dim': obs_dim, 'act_dim': act_dim, 'env': env_id}


def config_from_record(record):
    cfg = dict(record['config'])
    sac = SACConfig(**{**cfg.pop('sac'), 'hidden': tuple(record['config']['sac']['hidden'])})
    return ExpertConfig(**cfg, sac=sac)


def load_expert(workdir):
    """(sac, actor params, record) of the latest checkpoint under workdir."""
    if not os.path.isdir(os.path.join(workdir, 'checkpoints')):
        raise UserError(f'no expert under {workdir}; train one with `mcplanner expert train ant --workdir {workdir}`')
    mngr = _manager(workdir, read_only=True)
    step = mngr.latest_step()
    if step is None:
        raise UserError(
            f'no expert checkpoint under {workdir}/checkpoints; train one with `mcplanner expert train ant`'
        )
    record, _ = checkpoint.restore_record(mngr, step)
    config = config_from_record(record)
    sac = SAC(record['obs_dim'], record['act_dim'], config.sac)
    like = jax.tree.map(ocp.utils.to_shape_dtype_struct, sac.init(0))
    state = mngr.restore(step, args=ocp.args.Composite(agent=ocp.args.StandardRestore(like)))['agent']
    return sac, state.actor, {**record, 'step': int(step), 'workdir': os.path.abspath(workdir)}


def train_expert(
    workdir, config, resume=False, show_progress=True, env_factory=make_directional_ant, env_id='online-ant-xy-v0'
):
    env = env_factory()
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    sac = SAC(obs_dim, act_dim, config.sac)
    mngr = _manager(workdir)
    buffer = ReplayBuffer(min(config.buffer_size, config.steps), obs_dim, act_dim)
    state, step = _restore(mngr, sac.init(config.seed), buffer, config, resume, workdir)
    os.makedirs(workdir, exist_ok=True)
    record = _record(config, obs_dim, act_dim, env_id)
    write_json(os.path.join(workdir, 'config.json'), record)
    csv_path = os.path.join(workdir, 'episodes.csv')
    prior_minutes = minutes_until(csv_path, step) if step else 0.0
    logger = MetricsLogger(csv_path, resume_step=step if resume else None)

    np.random.seed([config.seed, step])  # the wrapper draws directions from numpy's global RNG
    obs, _ = env.reset(seed=int(np.random.default_rng([config.seed, step]).integers(2**31)))
    ep_return, ep_len = 0.0, 0
    base_key = jax.random.PRNGKey(config.seed + 1)
    t0, step0 = time.time(), step
    bar = tqdm(total=config.steps, initial=step, desc='SAC ant', unit='step', disable=not show_progress)
    last_metrics = {}
    while step < config.steps:
        rng = np.random.default_rng([config.seed, step, 1])  # per block, from the step: resume draws the same
        act_key = jax.random.fold_in(base_key, step)
        for _ in range(config.update_every):
            if step < config.start_steps:
                action = rng.uniform(-1.0, 1.0, act_dim).astype(np.float32)
            else:
                act_key, key = jax.random.split(act_key)
                action = np.asarray(policy(sac, state.actor, obs[None].astype(np.float32), key))[0]
            next_obs, reward, terminated, truncated, _ = env.step(action)
            buffer.add(obs, action, config.reward_scale * reward, next_obs, 0.0 if terminated else 1.0)
            ep_return += float(reward)
            ep_len += 1
            step += 1
            obs = next_obs
            if terminated or truncated:
                wall = prior_minutes + (time.time() - t0) / 60
                sps = (step - step0) / max(time.time() - t0, 1e-9)
                row = {'wall_minutes': wall, 'episode_return': ep_return, 'episode_length': ep_len, 'steps_per_s': sps}
                logger.log(step, {**row, **{k: float(v) for k, v in last_metrics.items()}})
                bar.set_postfix(ret=f'{ep_return:.1f}', len=ep_len)
                obs, _ = env.reset()
                ep_return, ep_len = 0.0, 0
        if step >= config.start_steps:
            batches = buffer.sample(rng, config.sac.batch_size, config.update_every)
            state, metrics = update_many(sac, state, batches)
            last_metrics = jax.device_get(metrics)
            if not all(np.isfinite(v) for v in last_metrics.values()):
                raise UserError(f'non-finite SAC loss at step {step}: {last_metrics}; the last good checkpoint is kept')
        bar.update(config.update_every)
        if step % config.checkpoint_every < config.update_every or step >= config.steps:
            _save(mngr, step, state, buffer, record)
    bar.close()
    env.close()
    return _summary(step, step0, (time.time() - t0) / 60, prior_minutes)


def _restore(mngr, state, buffer, config, resume, workdir):
    """(state, step) to start from: the fresh `state` at step 0, or, with --resume, the latest checkpoint's SAC
    state and replay buffer (loaded into `buffer`)."""
    if mngr.latest_step() is None:
        return state, 0
    if not resume:
        raise UserError(f'{workdir} already holds an expert; pass --resume to continue or choose another --workdir')
    step = int(mngr.latest_step())
    saved_record, _ = checkpoint.restore_record(mngr, step)
    filled = int(saved_record['buffer_size'])
    if filled > buffer.capacity:
        raise UserError(f'--resume: the saved buffer holds {filled} transitions, more than --steps {config.steps}')
    abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, {'agent': state, 'buffer': buffer.state(filled)})
    out = mngr.restore(step, args=ocp.args.Composite(saved=ocp.args.StandardRestore(abstract)))
    buffer.load(jax.tree.map(np.asarray, out['saved']['buffer']))
    return out['saved']['agent'], step


def _save(mngr, at, state, buffer, record):
    args = ocp.args.Composite(
        saved=ocp.args.StandardSave({'agent': state, 'buffer': buffer.state(buffer.size)}),
        agent=ocp.args.StandardSave(state),
        record=ocp.args.JsonSave({**record, 'buffer_size': buffer.size}),
    )
    mngr.save(int(at), args=args, force=True)
    mngr.wait_until_finished()


def _summary(step, step0, minutes, prior_minutes):
    return {
        'steps': step,
        'steps_this_run': step - step0,
        'minutes_this_run': round(minutes, 2),
        'train_minutes': round(prior_minutes + minutes, 2),
        'steps_per_s': round((step - step0) / max(minutes * 60, 1e-9), 1),
        'hardware': hardware.describe(),
    }


def minutes_until(csv_path, step=None):
    """Wall minutes of training up to `step` (default: the end), over every resumed run, from episodes.csv:
    its `wall_minutes` column, or step / steps_per_s for a log written before that column existed."""
    if not os.path.exists(csv_path):
        return 0.0
    rows = [r for r in read_csv(csv_path) if step is None or int(r['step']) <= step]
    if not rows:
        return 0.0
    last = rows[-1]
    if last.get('wall_minutes'):
        return float(last['wall_minutes'])
    return int(last['step']) / float(last['steps_per_s']) / 60.0
