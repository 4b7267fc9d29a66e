"""`mcplanner data make`: generate a dataset pair in the OGBench dataset dir, atomically, with progress; in chunks
that several processes collect at once and that a killed run keeps for the next one (data/chunks.py)."""

import concurrent.futures
import functools
import multiprocessing
import os
import time

import numpy as np
from tqdm import tqdm

from mcplanner import __version__, hardware
from mcplanner.data import files
from mcplanner.data.chunks import ChunkFolder, chunk_sizes
from mcplanner.data.collect import collect_chunk
from mcplanner.data.registry import EXPERT_FAMILIES, dataset_paths, get_spec


def make_dataset(
    name,
    directory=None,
    episodes=None,
    seed=0,
    force=False,
    command=None,
    show_progress=True,
    expert_dir=None,
    workers=1,
):
    """Generates NAME(.npz, -val.npz) unless both exist (official downloads are kept unless `force`), collecting
    its chunks in `workers` processes and reusing the chunks a killed run of the same plan left.

    Returns a dict with what was done: paths, episodes, transitions, minutes (None when kept as is).
    """
    spec = get_spec(name)
    train_path, val_path = dataset_paths(name, directory)
    if files.exists(name, directory) and not force:
        return {'dataset': name, 'status': 'exists', 'paths': [train_path, val_path], 'minutes': None}
    episodes = spec.episodes if episodes is None else int(episodes)
    if episodes < 1:
        raise ValueError(f'--episodes must be at least 1, got {episodes}')
    if workers < 1:
        raise ValueError(f'--workers must be at least 1, got {workers}')
    total = episodes + max(1, episodes // 10)
    expert_meta = None
    if spec.family in EXPERT_FAMILIES:
        expert_meta = _expert(EXPERT_FAMILIES[spec.family], expert_dir)[1]
    sizes = chunk_sizes(total, spec.episode_steps)
    chunks = ChunkFolder(name, directory, {'seed': seed, 'episodes': total, 'chunks': sizes, 'expert': expert_meta})
    if force:
        chunks.remove()
    reused = chunks.open()
    start = time.time()
    todo = [i for i in range(len(sizes)) if i not in chunks.done()]
    done_episodes = total - sum(sizes[i] for i in todo)
    with tqdm(total=total, initial=done_episodes, desc=f'collect {name}', unit='ep', disable=not show_progress) as bar:
        _collect_missing(spec, seed, sizes, todo, chunks, bar.update, workers, expert_dir)
    minutes = (time.time() - start) / 60
    arrays = chunks.load_all(len(sizes))
    split = episodes * spec.episode_steps
    train, val = {k: v[:split] for k, v in arrays.items()}, {k: v[split:] for k, v in arrays.items()}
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
        'chunk_episodes': sizes[0],
        'chunks_reused': reused,
        'workers': workers,
        'minutes': round(minutes, 3),
        'command': command,
        'hardware': hardware.describe(),
    }
    if expert_meta is not None:
        meta['expert'] = expert_meta  # in the sidecar only: OGBench reads the npz keys
    files.write_pair(name, train, val, meta, directory)
    chunks.remove()
    return {'status': 'generated', 'paths': [train_path, val_path], **meta}


def _collect_missing(spec, seed, sizes, todo, chunks, progress, workers, expert_dir):
    """Collects and saves the chunks `todo`: here, episode by episode on the progress bar, or in a pool of spawned
    processes (each saves its own chunks, so a killed parent loses at most the chunks in flight)."""
    if workers == 1 or len(todo) <= 1:
        for index in todo:
            action = _expert_action(spec, expert_dir)
            chunks.save(index, collect_chunk(spec, seed, index, sizes[index], action, progress=progress))
        return
    context = multiprocessing.get_context('spawn')  # fork is unsafe once JAX's threads are running
    with concurrent.futures.ProcessPoolExecutor(min(workers, len(todo)), mp_context=context) as pool:
        jobs = [
            pool.submit(_collect_chunk_file, spec.name, seed, i, sizes[i], expert_dir, chunks.file(i)) for i in todo
        ]
        for job in concurrent.futures.as_completed(jobs):
            progress(job.result())


def _collect_chunk_file(name, seed, index, count, expert_dir, path):
    """A pool worker's job: one chunk collected and written atomically to `path`; returns its episode count."""
    from mcplanner.storage import write_npz

    spec = get_spec(name)
    write_npz(path, **collect_chunk(spec, seed, index, count, _expert_action(spec, expert_dir)))
    return count


def _expert_action(spec, expert_dir):
    return _expert(EXPERT_FAMILIES[spec.family], expert_dir)[0] if spec.family in EXPERT_FAMILIES else None


def default_workers():
    """Collection processes when the CLI is not told: one per core, at most 8."""
    return max(1, min(8, os.cpu_count() or 1))


DEFAULT_EXPERT_DIRS = {'ant': 'runs/experts/ant'}


@functools.cache  # per process: the expert is loaded once, not per chunk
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
