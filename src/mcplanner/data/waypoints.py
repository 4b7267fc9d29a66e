"""The waypoints of a run: a fixed sample of its training observations, the dataset states through which
control/waypoints.py routes goals beyond one coarse window. Saved with the run so that planning needs no dataset
files.

Two draws (planner.waypoint_draw). 'random' (RUN/waypoints.npz): uniform over the data's rows, so dense where the
data lingers. A stitch dataset's agents hover at their goals for most of each episode and pass through dead ends
rarely, so a uniform sample leaves gaps: on pointmaze-medium-stitch, the 1024 random waypoints nearest task 4's
start (a dead-end cell) lie 18 steps from any waypoint outside it, beyond the graph's 8-step edges, so the start
was cut off from the graph and the agent hovered in place (docs/RESULTS.md). 'cover' (RUN/waypoints_cover.npz):
farthest-point sampling over the data (by maze position for the maze families, else over all standardized
coordinates), so the waypoints spread evenly over the space the data visits. Both are ordered so that the first W
are themselves a draw of W (farthest-point sampling's prefixes are its own W-point samples).
"""

import os

import numpy as np

from mcplanner.storage import read_npz, write_npz

FILE = 'waypoints.npz'
FILES = {'random': FILE, 'cover': 'waypoints_cover.npz'}
COUNT = 4096  # drawn at training time; planner.waypoints takes the first W
POOL = 65536  # rows that farthest-point sampling chooses from (uniform over the data)


def draw(observations, count, seed=0):
    """`count` distinct rows of observations [N, obs] (raw units), uniformly at random."""
    rng = np.random.default_rng(seed)
    idx = rng.choice(len(observations), size=min(count, len(observations)), replace=False)
    return np.asarray(observations, np.float32)[idx]


def cover(observations, count, seed=0, dims=None, pool=POOL):
    """`count` rows of observations [N, obs] (raw units) by farthest-point sampling: each next row is the one
    farthest (Euclidean, over coordinates `dims`, each scaled by its std) from all rows chosen so far; the first is
    drawn at random. Chooses from `pool` rows drawn uniformly (all rows when there are fewer)."""
    obs = np.asarray(observations, np.float32)
    rng = np.random.default_rng(seed)
    rows = rng.choice(len(obs), size=min(pool, len(obs)), replace=False)
    x = obs[rows][:, slice(None) if dims is None else slice(0, dims)]
    x = x / np.maximum(x.std(axis=0), 1e-6)
    chosen = np.empty(min(count, len(x)), np.int64)
    chosen[0] = rng.integers(len(x))
    nearest = np.sum((x - x[chosen[0]]) ** 2, axis=1)  # squared distance to the nearest chosen row
    for i in range(1, len(chosen)):
        chosen[i] = int(np.argmax(nearest))
        np.minimum(nearest, np.sum((x - x[chosen[i]]) ** 2, axis=1), out=nearest)
    return obs[rows[chosen]]


def save(workdir, states, method='random'):
    write_npz(os.path.join(workdir, FILES[method]), states=np.asarray(states, np.float32))


def load(workdir, method='random'):
    """The run's waypoints [W, obs] in raw units, or None when the run has none (trained before they existed)."""
    arrays = read_npz(os.path.join(workdir, FILES[method]), ['states'])
    return None if arrays is None else arrays[0].astype(np.float32)


def ensure(workdir, dataset, count, dataset_dir=None, seed=0, method='random'):
    """The first `count` waypoints of the run by `method` ('random' | 'cover'), drawn from its training file (and
    saved) if it has too few."""
    if method not in FILES:
        raise ValueError(f"planner.waypoint_draw must be one of {sorted(FILES)}, got '{method}'")
    states = load(workdir, method)
    if states is None or len(states) < count:
        from mcplanner.data import files
        from mcplanner.data.registry import get_spec

        train, _ = files.load_pair(dataset, dataset_dir)
        n = max(count, COUNT)
        if method == 'cover':
            dims = 2 if get_spec(dataset).family in ('pointmaze', 'antmaze') else None  # the agent's xy
            states = cover(train['observations'], n, seed, dims=dims)
        else:
            states = draw(train['observations'], n, seed)
        save(workdir, states, method)
    return states[:count]
