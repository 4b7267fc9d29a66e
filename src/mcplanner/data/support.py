"""Where the data has been: an occupancy grid of the training states' xy (RUN/support.npz), for line of sight.

Why: the critic is optimistic across walls at short range too. On giant-navigate the waypoint it picks lies
round a corner, the dense plan toward it cuts through the corner, and the agent presses against the wall for
hundreds of steps (docs/RESULTS.md, session 8). No agent in the data ever stood inside a wall, so a straight
segment whose points all fall in cells the data visited is one the agent can move along; control/sight.py
checks segments against this grid. The data's centres keep the body's clearance from walls by themselves.
"""

import os

import numpy as np

from mcplanner.storage import read_npz, write_npz

FILE = 'support.npz'
CELL = 0.5  # position units per grid cell (maze cells are 4 wide; a step moves at most ~0.3)


def grid(xy, cell=CELL):
    """(occupied [nx, ny] bool, origin [2]): cell (i, j) spans origin + (i, j) * cell .. + cell and is occupied
    where some row of `xy` [n, 2] lies in it. One cell of margin round the data stays free."""
    xy = np.asarray(xy, np.float64)[:, :2]
    if not len(xy) or not np.isfinite(xy).all():
        raise ValueError('support.grid needs finite xy rows')
    origin = np.floor(xy.min(0) / cell) * cell - cell
    idx = np.floor((xy - origin) / cell).astype(np.int64)
    occupied = np.zeros(idx.max(0) + 2, bool)
    occupied[idx[:, 0], idx[:, 1]] = True
    return occupied, origin.astype(np.float32)


def save(workdir, occupied, origin, cell=CELL):
    write_npz(os.path.join(workdir, FILE), occupied=occupied, origin=origin, cell=np.float32(cell))


def load(workdir):
    """(occupied, origin, cell) of the run, or None when it has none yet."""
    arrays = read_npz(os.path.join(workdir, FILE), ['occupied', 'origin', 'cell'])
    if arrays is None:
        return None
    occupied, origin, cell = arrays
    return occupied.astype(bool), origin.astype(np.float32), float(cell)


def ensure(workdir, dataset, dataset_dir=None):
    """The run's occupancy grid, computed from its training file (and saved) on first use."""
    got = load(workdir)
    if got is None:
        from mcplanner.data import files

        train, _ = files.load_pair(dataset, dataset_dir)
        got = (*grid(train['observations']), CELL)
        save(workdir, *got)
    return got
