"""Line of sight through the data's support: an occupancy grid of the training states' xy, and segments
checked against it in jax inside the planner's jitted decision.

The critic is optimistic across walls at short range too: on giant-navigate the waypoint it picks can lie round a
corner, the dense plan toward it cuts through the corner, and the agent presses against the wall. No agent in the
data ever stood inside a wall, so a straight segment whose points all fall in cells the data visited is one the
agent can move along (the data's centres keep the body's clearance from walls by themselves). With
routing.line_of_sight, routing/target.choose only hands the coarse level a target in sight: a goal out of sight
is routed through a waypoint, the best in sight (by the graph's distance to the goal) among the
SIGHT_CANDIDATES best reachable ones; the waypoint graph's edges, its last hops to the goals and the state's first
hops into it must be in sight too (routing/graph.py).

An evaluation goal carries the env's start/goal noise and can lie in a bin no training state visited (on
giant-navigate 16-20% of the protocol's goals do, up to about 1 position unit out): no segment ends in sight of
it, no last hop joins it to the graph, and the router falls back to the critic's direct estimate. With
routing.goal_slack > 0 a segment that ends at the goal is checked only farther than goal_slack from it (walls are
a whole maze cell, 4 units, thick: a segment through one still leaves the support farther out).

A centre in the support is not yet a body clear of the wall: the data's ants rounded corners closely, and a
segment that grazes the support's edge hands the ant a target whose straight line catches its legs on the corner.
With routing.sight_margin > 0 a segment must also keep that many position units from the support's edge (the
grid eroded by a disc, `clear`), except near its ends, within twice the margin of each: there the plain support is
enough, so that an ant pressed to a wall, a waypoint or a goal beside one keeps its segments.
"""

import flax
import jax.numpy as jnp
import numpy as np
from scipy import ndimage

CELL = 0.5  # position units per grid cell (maze cells are 4 wide; a step moves at most ~0.3)
POINTS = 32  # points along a segment, after its start (a reach of 31 steps spans at most ~9 units: <= cell / 2)
SIGHT_CANDIDATES = 512  # reachable waypoints, best first, checked for sight (a 31-step reach holds ~200)


@flax.struct.dataclass
class Sight:
    occupied: jnp.ndarray  # [nx, ny] bool
    origin: jnp.ndarray  # [2] raw xy of cell (0, 0)'s corner
    cell: jnp.ndarray  # [] cell size
    xy_mean: jnp.ndarray  # [2] the normalizer's, to map normalized states to raw xy
    xy_std: jnp.ndarray  # [2]
    goal_slack: jnp.ndarray = 0.0  # [] position units round a goal that `goal_in_sight` does not check
    clear: jnp.ndarray = None  # [nx, ny] bool: `occupied` eroded by the margin (equal to it without one)
    margin: jnp.ndarray = 0.0  # [] position units a segment keeps from the support's edge, away from its ends


def grid(xy, cell=CELL):
    """(occupied [nx, ny] bool, origin [2]): cell (i, j) spans origin + (i, j) * cell .. + cell and is occupied
    where some row of `xy` [n, 2] lies in it. One cell of margin round the data stays free."""
    xy = np.asarray(xy, np.float64)[:, :2]
    if not len(xy) or not np.isfinite(xy).all():
        raise ValueError('sight.grid needs finite xy rows')
    origin = np.floor(xy.min(0) / cell) * cell - cell
    idx = np.floor((xy - origin) / cell).astype(np.int64)
    occupied = np.zeros(idx.max(0) + 2, bool)
    occupied[idx[:, 0], idx[:, 1]] = True
    return occupied, origin.astype(np.float32)


def erode(occupied, cell, margin):
    """occupied [nx, ny] with every cell whose centre lies within `margin` position units of a free cell's centre
    made free (the grid's own free border counts as free)."""
    r = int(np.floor(margin / cell + 1e-6))
    if r <= 0:
        return np.asarray(occupied, bool)
    i, j = np.mgrid[-r : r + 1, -r : r + 1]
    disc = i**2 + j**2 <= (margin / cell) ** 2 + 1e-6
    return ndimage.binary_erosion(occupied, structure=disc, border_value=0)


def make(occupied, origin, cell, normalizer, goal_slack=0.0, margin=0.0):
    if margin < 0:
        raise ValueError(f'routing.sight_margin is {margin}; pass a distance >= 0 in position units')
    return Sight(
        jnp.asarray(occupied, bool),
        jnp.asarray(origin, jnp.float32),
        jnp.float32(cell),
        jnp.asarray(normalizer.obs_mean[:2], jnp.float32),
        jnp.asarray(normalizer.obs_std[:2], jnp.float32),
        jnp.float32(goal_slack),
        jnp.asarray(erode(occupied, cell, margin), bool),
        jnp.float32(margin),
    )


def in_sight(sight, a, b, end_slack=0.0):
    """a [..., obs], b [..., obs] (normalized, broadcastable) -> [...] bool: the segment a -> b stays in visited
    cells (the start itself is not checked: an agent pressed against a wall may stand where the data did not; nor
    are its points within `end_slack` position units of b), and clear of the support's edge by sight.margin
    beyond twice that margin from either end."""
    pa = a[..., :2] * sight.xy_std + sight.xy_mean
    pb = b[..., :2] * sight.xy_std + sight.xy_mean
    t = jnp.asarray(np.arange(1, POINTS + 1) / POINTS, jnp.float32)
    pts = pa[..., None, :] + t[:, None] * (pb - pa)[..., None, :]  # [..., P, 2]
    idx = jnp.floor((pts - sight.origin) / sight.cell).astype(jnp.int32)
    size = jnp.asarray(sight.occupied.shape, jnp.int32)
    inside = jnp.all((idx >= 0) & (idx < size), axis=-1)
    idx = jnp.clip(idx, 0, size - 1)
    to_end = jnp.linalg.norm(pts - pb[..., None, :], axis=-1)
    near_ends = jnp.minimum(jnp.linalg.norm(pts - pa[..., None, :], axis=-1), to_end) <= 2 * sight.margin
    clear = sight.occupied if sight.clear is None else sight.clear
    ok = sight.occupied[idx[..., 0], idx[..., 1]] & (near_ends | clear[idx[..., 0], idx[..., 1]])
    return jnp.all((inside & ok) | (to_end < end_slack), axis=-1)  # strict: 0 leaves every point checked


def goal_in_sight(sight, a, goal):
    """in_sight for a segment that ends at an evaluation goal: its last `sight.goal_slack` units are not checked."""
    return in_sight(sight, a, goal, sight.goal_slack)
