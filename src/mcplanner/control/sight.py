"""Line of sight through the data's support (data/support.py), in jax inside the planner's jitted decision.

A segment between two states is in sight where every point sampled along it lies in a grid cell the data
visited. With planner.line_of_sight, control/waypoints.choose only hands the coarse level a target in sight:
a goal out of sight is routed through a waypoint, and the waypoint is the best in sight (by the graph's
distance to the goal) among the SIGHT_CANDIDATES best reachable ones; the waypoint graph's edges, its last hops
to the goals and the state's first hops into it must be in sight too (control/waypoint_graph.py), so that no
distance passes through a wall the critic is optimistic about.
"""

import flax
import jax.numpy as jnp
import numpy as np

POINTS = 32  # points along a segment, after its start (a reach of 31 steps spans at most ~9 units: <= cell / 2)
SIGHT_CANDIDATES = 512  # reachable waypoints, best first, checked for sight (a 31-step reach holds ~200)


@flax.struct.dataclass
class Sight:
    occupied: jnp.ndarray  # [nx, ny] bool
    origin: jnp.ndarray  # [2] raw xy of cell (0, 0)'s corner
    cell: jnp.ndarray  # [] cell size
    xy_mean: jnp.ndarray  # [2] the normalizer's, to map normalized states to raw xy
    xy_std: jnp.ndarray  # [2]


def make(occupied, origin, cell, normalizer):
    return Sight(
        jnp.asarray(occupied, bool),
        jnp.asarray(origin, jnp.float32),
        jnp.float32(cell),
        jnp.asarray(normalizer.obs_mean[:2], jnp.float32),
        jnp.asarray(normalizer.obs_std[:2], jnp.float32),
    )


def in_sight(sight, a, b):
    """a [..., obs], b [..., obs] (normalized, broadcastable) -> [...] bool: the segment a -> b stays in visited
    cells (the start itself is not checked: an agent pressed against a wall may stand where the data did not)."""
    pa = a[..., :2] * sight.xy_std + sight.xy_mean
    pb = b[..., :2] * sight.xy_std + sight.xy_mean
    t = jnp.asarray(np.arange(1, POINTS + 1) / POINTS, jnp.float32)
    pts = pa[..., None, :] + t[:, None] * (pb - pa)[..., None, :]  # [..., P, 2]
    idx = jnp.floor((pts - sight.origin) / sight.cell).astype(jnp.int32)
    size = jnp.asarray(sight.occupied.shape, jnp.int32)
    inside = jnp.all((idx >= 0) & (idx < size), axis=-1)
    idx = jnp.clip(idx, 0, size - 1)
    return jnp.all(inside & sight.occupied[idx[..., 0], idx[..., 1]], axis=-1)
