"""The waypoints of a run: a fixed sample of its training observations, the dataset states through which
routing/target.py routes goals beyond one coarse window (kept in the run folder by routing/run_files.py).

Two draws (routing.draw). 'random': uniform over the data's rows, so dense where the data lingers. A stitch
dataset's agents hover at their goals for most of each episode and pass through dead ends rarely, so a uniform
sample leaves gaps: on pointmaze-medium-stitch, the 1024 random waypoints nearest task 4's start (a dead-end cell)
lie 18 steps from any waypoint outside it, beyond the graph's 8-step edges, so the start was cut off from the graph
and the agent hovered in place (docs/DESIGN.md). 'cover': farthest-point sampling over the data (by maze position
for the maze families, else over all standardized coordinates), so the waypoints spread evenly over the space the
data visits. Both are ordered so that the first W are themselves a draw of W (farthest-point sampling's prefixes are
its own W-point samples).
"""

import numpy as np

COUNT = 4096  # drawn once per run; routing.waypoints takes the first W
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
