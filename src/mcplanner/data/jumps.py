"""Jumps in the data: transitions that move the agent much farther than one step can (a teleporter).

A jump is a step whose xy displacement exceeds JUMP_FACTOR times the data's 99th-percentile step. The model's
windows never straddle one (train.split_at_jumps: no smooth trajectory joins a teleporter's two sides), and the
planner's routing keeps out of the teleporters whose landings vary (planners/routing/hazards.py).
"""

import numpy as np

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
    """terminals with each jump's origin row marked as an episode end too, for the model's windows."""
    out = np.asarray(terminals, bool).copy()
    out[rows(observations, terminals)[0]] = True
    return out
