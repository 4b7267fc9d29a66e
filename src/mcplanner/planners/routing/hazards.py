"""Staying out of the data's gambles with routing.avoid_jumps.

pointmaze-teleport's teleporters send an agent that comes within 1.5 units of one to one of three exits at
random, one of them a closed cell. The critic is an upper-expectile value, so it rates a teleporter by its best
exit and its distances across the maze through one are short; the waypoint graph would route into teleporters.
From the data alone (data/jumps.py finds the jumps): jumps whose origins lie together form one source, and a
source is a gamble where its landings spread over more than one jump's length. Each gamble is a disc (the centre
of its origins and their largest distance from it, plus routing.jump_margin): the waypoints inside a disc are
dropped, and every candidate plan with a state inside one scores PENALTY worse, at both levels. A maze without
jumps has no discs, and the option does nothing there.
"""

import flax
import jax.numpy as jnp
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from mcplanner.data.jumps import JUMP_FACTOR, find

PENALTY = 1e4  # added to the score of a plan that enters a disc: larger than any terminal error and value


@flax.struct.dataclass
class Discs:
    centres: jnp.ndarray  # [Z, 2] raw xy
    radii: jnp.ndarray  # [Z] gamble radius + margin
    obs_mean: jnp.ndarray  # [2] the normalizer's, to read plans' xy in raw units
    obs_std: jnp.ndarray  # [2]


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
    """(centres [Z, 2], radii [Z]) of one dataset's gamble discs (raw units, without the margin)."""
    origins, landings, step = find(observations, terminals)
    return gambles(origins, landings, step)


def discs(centres, radii, margin, normalizer):
    """Discs for the planner's score, or None where the data has no gambles."""
    if len(centres) == 0:
        return None
    return Discs(
        centres=jnp.asarray(centres, jnp.float32),
        radii=jnp.asarray(radii, jnp.float32) + float(margin),
        obs_mean=jnp.asarray(normalizer.obs_mean[:2]),
        obs_std=jnp.asarray(normalizer.obs_std[:2]),
    )


def outside(xy, centres, radii, margin):
    """[n] True where raw xy [n, 2] lies outside every disc (numpy)."""
    if len(centres) == 0:
        return np.ones(len(xy), bool)
    d = np.linalg.norm(np.asarray(xy)[:, None, :2] - np.asarray(centres)[None], axis=-1)
    return (d >= np.asarray(radii)[None] + margin).all(axis=1)


def entered(states_n, d):
    """[M] 1.0 where a plan [M, H, obs] (normalized) has a state inside a disc, else 0.0."""
    xy = states_n[..., :2] * d.obs_std + d.obs_mean  # [M, H, 2]
    dist = jnp.linalg.norm(xy[:, :, None, :] - d.centres[None, None], axis=-1)  # [M, H, Z]
    return jnp.any(dist < d.radii, axis=(1, 2)).astype(jnp.float32)
