"""`mcplanner data make`: generate a dataset pair in the OGBench dataset dir, atomically, with progress."""

import time

import numpy as np
from tqdm import tqdm

from mcplanner import __version__, hardware
from mcplanner.data import files
from mcplanner.data.collect import collect
from mcplanner.data.registry import EXPERT_FAMILIES, dataset_paths, get_spec


def make_dataset(
    name, directory=None, episodes=None, seed=0, force=False, command=None, show_progress=True, expert_dir=None
):
    """Generates NAME(.npz, -val.npz) unless both exist (official downloads are kept unless `force`).

    Returns a dict with what was done: paths, episodes, transitions, minutes (None when kept as is).
    """
    spec = get_spec(name)
    train_path, val_path = dataset_paths(name, directory)
    if files.exists(name, directory) and not force:
        return {'dataset': name, 'status': 'exists', 'paths': [train_path, val_path], 'minutes': None}
    episodes = spec.episodes if episodes is None else int(episodes)
    if episodes < 1:
        raise ValueError(f'--episodes must be at least 1, got {episodes}')
    total = episodes + max(1, episodes // 10)
    expert_action, expert_meta = None, None
    if spec.family in EXPERT_FAMILIES:
        expert_action, expert_meta = _expert(EXPERT_FAMILIES[spec.family], expert_dir)
    start = time.time()
    with tqdm(total=total, desc=f'collect {name}', unit='ep', disable=not show_progress) as bar:
        train, val = collect(spec, episodes, seed, progress=bar.update, expert_action=expert_action)
    minutes = (time.time() - start) / 60
    meta = {
        'dataset': name,
        'generator': f'mcplanner {__version__}',
        'protocol': {'env': spec.env_name, 'kind': spec.kind, 'noise': spec.noise, 'episode_steps': spec.episode_steps},
        'seed': seed,
        'episodes': episodes,
        'val_episodes': total - episodes,
        'transitions': int(len(train['observations'])),
        'val_transitions': int(len(val['observations'])),
        'full_size': episodes == spec.episodes,
        'minutes': round(minutes, 3),
        'command': command,
        'hardware': hardware.describe(),
    }
    if expert_meta is not None:
        meta['expert'] = expert_meta  # in the sidecar only: OGBench reads the npz keys
    files.write_pair(name, train, val, meta, directory)
    return {'status': 'generated', 'paths': [train_path, val_path], **meta}


DEFAULT_EXPERT_DIRS = {'ant': 'runs/experts/ant'}


def _expert(agent, expert_dir):
    """(ob, direction) -> noise-free expert action, and what identifies the expert in the dataset's metadata."""
    from mcplanner.expert.envs import maze_policy
    from mcplanner.expert.train import load_expert

    sac, actor, record = load_expert(expert_dir or DEFAULT_EXPERT_DIRS[agent])
    batched = maze_policy(sac, actor)

    def act(ob, direction):
        return batched(np.asarray(ob)[None], np.asarray(direction)[None])[0]

    meta = {'agent': agent, 'workdir': record['workdir'], 'step': record['step'], 'env': record['env']}
    return act, meta
