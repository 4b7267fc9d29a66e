"""Jumps in the data: transitions that move the agent much farther than one step can (a teleporter), and the
places where the data's jumps land in more than one spot (RUN/jumps.npz).

Why: pointmaze-teleport's teleporters send an agent that comes within 1.5 units of one to one of three exits at
random, one of them a closed cell. The critic is an upper-expectile value, so it rates a teleporter by its best
exit and its distances across the maze through one are short; the waypoint graph then routes into teleporters
(2.4% success on teleport-navigate, docs/RESULTS.md). From the data alone: a jump is a step whose xy displacement
exceeds JUMP_FACTOR times the data's 99th-percentile step; jumps whose origins lie together form one source;
a source is a gamble where its landings spread over more than one jump's length. Each gamble is kept as a disc
(the centre of its origins, and their largest distance from it), which planning with planner.avoid_jumps stays
out of (control/hazards.py). A maze without jumps has no discs, and the option does nothing there.
"""

import os

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from mcplanner.storage import read_npz, write_npz

FILE = 'jumps.npz'
JUMP_FACTOR = 4.0  # a jump: displacement > 4 x the 99th-percentile step (PointMaze: > 1.13 units; teleports >= 2.4)


def rows(observations, terminals, dims=2):
    """(rows [J], step): the rows after which the agent jumps (inside an episode), and `step`, the
    99th-percentile displacement of a step, over the first `dims` coordinates (the agent's xy)."""
    xy = np.asarray(observations, np.float32)[:, :dims]
    same = ~np.asarray(terminals, bool)[:-1]  # transitions inside an episode
    moved = np.linalg.norm(xy[1:] - xy[:-1], axis=1)
    step = float(np.quantile(moved[same], 0.99)) if same.any() else 0.0
    return np.flatnonzero(same & (moved > JUMP_FACTOR * step)), step


def find(observations, terminals, dims=2):
    """(origins [J, dims], landings [J, dims], step) of the jumps in one dataset (raw units); see rows()."""
    xy = np.asarray(observations, np.float32)[:, :dims]
    idx, step = rows(observations, terminals, dims)
    return xy[idx], xy[idx + 1], step


def split(observations, terminals):
    """terminals with each jump's origin row marked as an episode end too: the model's windows (data/sampler.py)
    then never straddle a teleport, whose two sides no smooth trajectory joins (train.split_at_jumps)."""
    out = np.asarray(terminals, bool).copy()
    out[rows(observations, terminals)[0]] = True
    return out


def gambles(origins, landings, step):
    """Discs (centres [Z, dims], radii [Z]) around the sources whose landings spread: origins closer than
    JUMP_FACTOR * step form one source (connected components)."""
    dims = origins.shape[1] if origins.ndim == 2 else 2
    if len(origins) == 0:
        return np.zeros((0, dims), np.float32), np.zeros(0, np.float32)
    near = cKDTree(origins).query_pairs(JUMP_FACTOR * step, output_type='ndarray')
    n = len(origins)
    pairs = coo_matrix((np.ones(len(near)), (near[:, 0], near[:, 1])), shape=(n, n))
    _, label = connected_components(pairs, directed=False)
    centres, radii = [], []
    for c in np.unique(label):
        at = label == c
        land = landings[at]
        if np.linalg.norm(land - land.mean(0), axis=1).max() <= JUMP_FACTOR * step:
            continue  # one landing spot: a deterministic shortcut, not a gamble
        centre = origins[at].mean(0)
        centres.append(centre)
        radii.append(np.linalg.norm(origins[at] - centre, axis=1).max())
    return np.asarray(centres, np.float32).reshape(-1, dims), np.asarray(radii, np.float32)


def of(observations, terminals):
    """(centres [Z, 2], radii [Z], step) of one dataset: its gamble discs and its 99th-percentile step."""
    origins, landings, step = find(observations, terminals)
    return (*gambles(origins, landings, step), step)


def save(workdir, centres, radii, step):
    write_npz(os.path.join(workdir, FILE), centres=centres, radii=radii, step=np.float32(step))


def load(workdir):
    """(centres [Z, 2], radii [Z], step) of the run, or None when it has none yet."""
    arrays = read_npz(os.path.join(workdir, FILE), ['centres', 'radii', 'step'])
    if arrays is None:
        return None
    centres, radii, step = arrays
    return centres.astype(np.float32), radii.astype(np.float32), float(step)


def ensure(workdir, dataset, dataset_dir=None):
    """The run's gamble discs, computed from its training file (and saved) on first use."""
    got = load(workdir)
    if got is None:
        from mcplanner.data import files

        train, _ = files.load_pair(dataset, dataset_dir)
        got = of(train['observations'], train['terminals'])
        save(workdir, *got)
    return got
