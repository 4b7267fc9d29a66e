"""Loss terms of Eq. 15, each per sample so that callers can weight or sub-batch them."""

import jax
import jax.numpy as jnp


def pseudo_huber(a, b):
    """d(a, b) = sqrt(||a - b||^2 + c^2) - c with c = 0.00054 sqrt(d), d the elements per sample -> [B]."""
    d = a[0].size
    c = 0.00054 * jnp.sqrt(d)
    sq = jnp.sum((a - b).reshape(a.shape[0], -1) ** 2, axis=-1)
    return jnp.sqrt(sq + c**2) - c


def squared_error(a, b):
    """||a - b||^2 per sample (Eq. 12) -> [B]."""
    return jnp.sum((a - b).reshape(a.shape[0], -1) ** 2, axis=-1)


def control_orthogonality(f, eps, rng, normalized=False):
    """Unbiased estimate of sum_{i != j} ((d tau / d eps_i)^T (d tau / d eps_j))^2 per sample (Eq. 14).

    With A = J^T J, split the latent dimensions at random into two halves P, Q and draw Rademacher probes
    v (on P) and w (on Q): E[(v^T A w)^2] = 1/4 sum_{i != j} A_ij^2, since each ordered pair i != j lands in
    P x Q with probability 1/4 and diagonal pairs never do. v^T A w = (J v) . (J w) takes two jvps: no dense
    Jacobian. `f` maps a batch of latents [B, ...] to plans [B, ...], each sample on its own.

    `normalized` returns the squared cosine between J v and J w instead: 0 exactly when the two groups of
    columns are orthogonal, and unchanged when J is scaled, so shrinking the Jacobian (a plan that ignores
    eps) no longer lowers it. Not an unbiased estimate of a sum over pairs; a scale-free alternative to Eq. 14.
    """
    k_part, k_v, k_w = jax.random.split(rng, 3)
    part = jax.random.bernoulli(k_part, 0.5, eps.shape).astype(eps.dtype)
    v = jax.random.rademacher(k_v, eps.shape, eps.dtype) * part
    w = jax.random.rademacher(k_w, eps.shape, eps.dtype) * (1.0 - part)
    jv, jw = jax.vmap(lambda tangent: jax.jvp(f, (eps,), (tangent,))[1])(jnp.stack([v, w]))
    flat = lambda a: a.reshape(eps.shape[0], -1)  # noqa: E731
    dot = jnp.sum(flat(jv * jw), axis=-1)
    if normalized:
        return dot**2 / (jnp.sum(flat(jv**2), -1) * jnp.sum(flat(jw**2), -1) + 1e-12)
    return 4.0 * dot**2
