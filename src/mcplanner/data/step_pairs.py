"""Pairs of training states a known number of steps apart inside one episode (RUN/step_pairs.npz), from which
control/step_scale.py calibrates the critic's steps to real environment steps. Saved with the run, like its
waypoints, so that planning needs no dataset files; older runs draw them from the dataset on first use."""

import os

import numpy as np

from mcplanner.errors import UserError
from mcplanner.storage import read_npz, write_npz

FILE = 'step_pairs.npz'
OFFSETS = (1, 2, 4, 8, 16, 31)  # short range, where an expert's k steps are close to the shortest path
PER_OFFSET = 512


def draw(observations, terminals, offsets=OFFSETS, per_offset=PER_OFFSET, seed=0):
    """(a [P, obs], b [P, obs], k [P]): b is k steps after a in the same episode (raw units)."""
    obs = np.asarray(observations, np.float32)
    episode = np.concatenate([[0], np.cumsum(np.asarray(terminals, bool)[:-1])])  # episode id of every row
    rng = np.random.default_rng(seed)
    a, b, k = [], [], []
    for off in offsets:
        if len(obs) <= off:
            continue
        i = rng.integers(0, len(obs) - off, 4 * per_offset)
        i = i[episode[i] == episode[i + off]][:per_offset]
        a.append(obs[i]), b.append(obs[i + off]), k.append(np.full(len(i), off, np.int32))
    if not a or not sum(len(x) for x in a):
        raise UserError(f'no episode is longer than {min(offsets)} steps; step pairs need longer episodes')
    return np.concatenate(a), np.concatenate(b), np.concatenate(k)


def moving(pairs, share=0.5, quantile=0.9):
    """The pairs whose xy moved at least `share` of the `quantile` displacement of their offset.

    A pair k steps apart says "reachable in k steps", close to the shortest path only while the expert moves.
    Stitch episodes (OGBench: a goal 4 cells away, 201 steps) reach their goal in ~80 steps and hover there for
    the rest: on pointmaze-large-stitch 60% of the pairs 31 steps apart are under 0.5 apart, so all-pair medians
    put the critic's 0.6 steps at 31 real steps. Relative to each offset's own spread, so no unit is assumed.
    """
    a, b, k = pairs
    moved = np.linalg.norm(np.asarray(a)[:, :2] - np.asarray(b)[:, :2], axis=1)
    keep = np.zeros(len(k), bool)
    for off in np.unique(k):
        at = k == off
        keep |= at & (moved >= share * np.quantile(moved[at], quantile))
    return a[keep], b[keep], k[keep]


def save(workdir, pairs):
    a, b, k = pairs
    write_npz(
        os.path.join(workdir, FILE), a=np.asarray(a, np.float32), b=np.asarray(b, np.float32), k=np.asarray(k, np.int32)
    )


def load(workdir):
    """The run's (a, b, k), or None when it has none (trained before they existed)."""
    arrays = read_npz(os.path.join(workdir, FILE), ['a', 'b', 'k'])
    return None if arrays is None else tuple(arrays)


def ensure(workdir, dataset, dataset_dir=None, seed=0):
    pairs = load(workdir)
    if pairs is None:
        from mcplanner.data import files

        train, _ = files.load_pair(dataset, dataset_dir)
        pairs = draw(train['observations'], train['terminals'], seed=seed)
        save(workdir, pairs)
    return pairs
