"""Dataset files in OGBench's layout: `NAME.npz` + `NAME-val.npz` (+ our `NAME.meta.json` sidecar).

Writes are atomic and ordered (validation file first, train file last), so a killed run never leaves a pair that
`ogbench.make_env_and_datasets` would load; reads check the file and say how to regenerate a bad one.
"""

import os
import zipfile

import numpy as np

from mcplanner.data.registry import dataset_paths
from mcplanner.errors import UserError
from mcplanner.storage import atomic_path, read_json, write_json

REQUIRED_KEYS = ('observations', 'actions', 'terminals')


def meta_path(name, directory=None):
    return dataset_paths(name, directory)[0].replace('.npz', '.meta.json')


def exists(name, directory=None):
    train, val = dataset_paths(name, directory)
    return os.path.exists(train) and os.path.exists(val)


def _save_npz(path, arrays):
    with atomic_path(path) as tmp:
        with open(tmp, 'wb') as f:
            np.savez_compressed(f, **arrays)


def write_pair(name, train, val, meta, directory=None):
    train_path, val_path = dataset_paths(name, directory)
    _save_npz(val_path, val)
    _save_npz(train_path, train)  # last: the pair becomes loadable only when both are complete
    write_json(meta_path(name, directory), meta)
    return train_path, val_path


def load_file(path, name):
    """Loads one npz fully into memory; a missing, truncated or corrupt file raises UserError naming the fix."""
    fix = f'regenerate it with `mcplanner data make {name} --force`'
    if not os.path.exists(path):
        raise UserError(f'dataset file {path} does not exist; create it with `mcplanner data make {name}`')
    try:
        with np.load(path) as f:
            missing = [k for k in REQUIRED_KEYS if k not in f.files]
            if missing:
                raise UserError(f'dataset file {path} lacks keys {missing}; {fix}')
            arrays = {k: f[k] for k in f.files}
    except UserError:
        raise
    except (zipfile.BadZipFile, EOFError, ValueError, OSError, KeyError) as e:
        raise UserError(f'dataset file {path} is truncated or corrupt ({type(e).__name__}: {e}); {fix}') from e
    n = len(arrays['observations'])
    if len(arrays['actions']) != n or len(arrays['terminals']) != n or n == 0:
        raise UserError(f'dataset file {path} has inconsistent lengths; {fix}')
    if not np.isfinite(arrays['observations']).all() or not np.isfinite(arrays['actions']).all():
        raise UserError(f'dataset file {path} contains NaN or Inf; {fix}')
    if not bool(arrays['terminals'][-1]):
        raise UserError(f'dataset file {path} does not end on an episode boundary; {fix}')
    return arrays


def load_pair(name, directory=None):
    train_path, val_path = dataset_paths(name, directory)
    return load_file(train_path, name), load_file(val_path, name)


def episode_ids(terminals):
    """[N] int: the episode each row belongs to (0, 1, ...), a new one after every terminal step."""
    return np.concatenate([[0], np.cumsum(np.asarray(terminals, bool)[:-1])])


def episode_bounds(terminals):
    """(starts, ends) index arrays of each episode; `ends` is inclusive (the terminal step)."""
    ends = np.flatnonzero(np.asarray(terminals, dtype=bool))
    starts = np.concatenate([[0], ends[:-1] + 1])
    return starts, ends


def info(name, directory=None):
    """Summary of a generated or downloaded dataset pair, as a JSON-able dict."""
    out = {'dataset': name}
    for split, path in zip(['train', 'val'], dataset_paths(name, directory), strict=True):
        arrays = load_file(path, name)
        starts, ends = episode_bounds(arrays['terminals'])
        lengths = ends - starts + 1
        obs, act = arrays['observations'], arrays['actions']
        out[split] = {
            'path': path,
            'file_mb': round(os.path.getsize(path) / 2**20, 2),
            'transitions': int(len(obs)),
            'episodes': int(len(starts)),
            'episode_length': {'min': int(lengths.min()), 'max': int(lengths.max()), 'mean': float(lengths.mean())},
            'observation_dim': int(obs.shape[1]),
            'action_dim': int(act.shape[1]),
            'observation_min': obs.min(0).round(3).tolist(),
            'observation_max': obs.max(0).round(3).tolist(),
            'action_min': act.min(0).round(3).tolist(),
            'action_max': act.max(0).round(3).tolist(),
        }
    meta = read_json(meta_path(name, directory))
    if meta is not None:
        out['meta'] = meta
    return out
