"""Staying out of the data's gambles (data/jumps.py) with planner.avoid_jumps: the waypoints inside a gamble's
disc are dropped, and every candidate plan with a state inside a disc scores PENALTY worse, at both levels. A
disc is the gamble's radius plus planner.jump_margin (position units). (The critic's short distances through a
teleporter are planner.travel_bound's business: control/waypoint_graph.travel_bound.)"""

import flax
import jax.numpy as jnp
import numpy as np

PENALTY = 1e4  # added to the score of a plan that enters a disc: larger than any terminal error and value


@flax.struct.dataclass
class Discs:
    centres: jnp.ndarray  # [Z, 2] raw xy
    radii: jnp.ndarray  # [Z] gamble radius + margin
    obs_mean: jnp.ndarray  # [2] the normalizer's, to read plans' xy in raw units
    obs_std: jnp.ndarray  # [2]


def discs(centres, radii, margin, normalizer):
    """Discs for plan(), or None where the data has no gambles."""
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
