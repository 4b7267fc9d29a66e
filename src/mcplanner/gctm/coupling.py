"""Conditional OT pairing of trajectories with latent codes (Sec. 4.1, Alg. 1 lines 5-9).

The prior x1 = prior(c) + eps is deterministic in the condition except for the latent eps, so re-pairing whole
priors across a batch would hand trajectory i the start and goal of trajectory j. We keep each trajectory's own
condition and solve entropic OT between trajectories and the batch's latent codes instead:
C_ij = ||tau_i - (prior(c_i) + eps_j)||^2. The condition stays consistent with the pair by construction, and the
coupling still minimizes the transport cost E||x0 - x1||^2 over the pairings that are admissible.
"""

import jax
import jax.numpy as jnp
from ott.geometry import geometry
from ott.problems.linear import linear_problem
from ott.solvers.linear import sinkhorn


def sinkhorn_plan(cost, epsilon=0.01, iterations=30):
    """Entropic OT plan between uniform marginals; epsilon relative to the mean cost."""
    geom = geometry.Geometry(cost_matrix=cost, epsilon=epsilon, relative_epsilon='mean')
    solver = sinkhorn.Sinkhorn(max_iterations=iterations, min_iterations=iterations, threshold=0.0)
    return solver(linear_problem.LinearProblem(geom)).matrix


def sample_pairs(plan, rng):
    """One column index per row, drawn from that row of the plan."""
    return jax.random.categorical(rng, jnp.log(plan + 1e-30), axis=-1)


def pair_latents(x0, prior_base, eps, rng, epsilon=0.01, iterations=30):
    """Reorders eps [B, ...] so that eps[perm[i]] goes with trajectory i; returns (eps_paired, plan)."""
    b = x0.shape[0]
    resid = (x0 - prior_base).reshape(b, -1)  # ||tau_i - prior_i - eps_j||^2, expanded
    e = eps.reshape(b, -1)
    cost = jnp.sum(resid**2, 1)[:, None] + jnp.sum(e**2, 1)[None, :] - 2.0 * resid @ e.T
    plan = sinkhorn_plan(cost, epsilon, iterations)
    idx = sample_pairs(plan, rng)
    return eps[idx], plan
