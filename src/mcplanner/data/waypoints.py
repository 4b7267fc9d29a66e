"""The waypoints of a run: a fixed sample of its training observations (RUN/waypoints.npz), the dataset states
through which control/waypoints.py routes goals beyond one coarse window. Saved with the run so that planning
needs no dataset files."""

import os

import numpy as np

from mcplanner.storage import read_npz, write_npz

FILE = 'waypoints.npz'
COUNT = 4096  # drawn at training time; planner.waypoints takes the first W


def draw(observations, count, seed=0):
    """`count` distinct rows of observations [N, obs] (raw units), uniformly at random."""
    rng = np.random.default_rng(seed)
    idx = rng.choice(len(observations), size=min(count, len(observations)), replace=False)
    return np.asarray(observations, np.float32)[idx]


def save(workdir, states):
    write_npz(os.path.join(workdir, FILE), states=np.asarray(states, np.float32))


def load(workdir):
    """The run's waypoints [W, obs] in raw units, or None when the run has none (trained before they existed)."""
    arrays = read_npz(os.path.join(workdir, FILE), ['states'])
    return None if arrays is None else arrays[0].astype(np.float32)


def ensure(workdir, dataset, count, dataset_dir=None, seed=0):
    """The first `count` waypoints of the run, drawn from its training file (and saved) if it has too few."""
    states = load(workdir)
    if states is None or len(states) < count:
        from mcplanner.data import files

        train, _ = files.load_pair(dataset, dataset_dir)
        states = draw(train['observations'], max(count, COUNT), seed)
        save(workdir, states)
    return states[:count]
