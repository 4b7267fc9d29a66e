"""The paper's math under jax.jit, against hand-computed values."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mcplanner.gctm.coupling import pair_latents, sinkhorn_plan
from mcplanner.gctm.losses import control_orthogonality, pseudo_huber, squared_error
from mcplanner.gctm.ode import heun_solve, heun_step
from mcplanner.gctm.parametrization import G_from_g, preconditioning
from mcplanner.gctm.prior import interpolate, linear_prior
from mcplanner.gctm.time_grid import fm_time_grid, karras_sigmas, num_steps, train_grid


def test_G_identity_at_s_equals_t_and_g_at_s_zero():
    x = jnp.arange(12.0).reshape(2, 3, 2)
    g = -x + 5.0
    t = jnp.array([0.7, 0.3])
    np.testing.assert_allclose(jax.jit(G_from_g)(x, t, t, g), x)
    np.testing.assert_allclose(jax.jit(G_from_g)(x, t, jnp.zeros(2), g), g)
    # s = t/2 -> halfway between x and g
    np.testing.assert_allclose(G_from_g(x, t, t / 2, g), 0.5 * x + 0.5 * g, rtol=1e-6)
    # t = s = 0 stays finite and gives x
    np.testing.assert_allclose(G_from_g(x, jnp.zeros(2), jnp.zeros(2), g), x)


def test_time_grid_endpoints_and_monotone():
    for n in (4, 8, 1024):
        t = np.asarray(jax.jit(fm_time_grid, static_argnums=0)(n))
        assert t.shape == (n + 1,) and t[0] == 0.0 and t[-1] == 1.0
        assert (np.diff(t) > 0).all()
    s = np.asarray(karras_sigmas(4))
    assert s[0] == pytest.approx(0.002, rel=1e-5) and s[-1] == pytest.approx(80.0, rel=1e-5)
    t = np.asarray(fm_time_grid(4))
    assert t[1] == pytest.approx(s[1] / (1 + s[1]), rel=1e-6)


def test_train_grid_is_the_grid_padded_with_ones():
    grid = train_grid(8, 17)
    np.testing.assert_array_equal(grid.times[:9], np.asarray(fm_time_grid(8)))
    np.testing.assert_array_equal(grid.times[9:], np.ones(8, np.float32))
    assert grid.times.dtype == np.float32 and int(grid.n) == 8
    with pytest.raises(ValueError, match='N = 16 needs length >= 17'):
        train_grid(16, 16)


def test_num_steps_doubles():
    assert [num_steps(k, 4, 100_000, 1024) for k in (0, 99_999, 100_000, 250_000)] == [4, 4, 8, 16]
    assert num_steps(10**7, 4, 100_000, 1024) == 1024


def test_heun_exact_when_velocity_is_linear_in_time():
    # g(x, t) = x - t (a + b t) gives dx/dt = a + b t: the trapezoid rule (Heun) integrates it exactly.
    a, b = 0.7, -1.3
    den = lambda x, t: x - (t * (a + b * t))[:, None, None]  # noqa: E731
    x = jnp.ones((3, 4, 2))
    t, u = jnp.array([0.9, 0.5, 0.3]), jnp.array([0.4, 0.1, 0.25])
    out = jax.jit(lambda x: heun_step(den, x, t, u))(x)
    exact = 1.0 + a * (u - t) + 0.5 * b * (u**2 - t**2)
    np.testing.assert_allclose(out, np.broadcast_to(exact[:, None, None], x.shape), rtol=1e-5)
    # chained steps with a no-op step (equal times)
    times = jnp.stack([t, (t + u) / 2, (t + u) / 2, u])
    np.testing.assert_allclose(heun_solve(den, x, times), out, rtol=1e-5)


def test_euler_on_final_step_into_zero():
    den = lambda x, t: jnp.zeros_like(x) + 2.0  # noqa: E731  (x0-prediction 2 everywhere)
    x = jnp.full((1, 2, 1), 5.0)
    out = heun_step(den, x, jnp.array([0.5]), jnp.array([0.0]))
    # Euler: x + (0 - 0.5) * (5 - 2) / 0.5 = 2: straight to the prediction
    np.testing.assert_allclose(out, 2.0)


def test_pseudo_huber_exact():
    a = jnp.zeros((2, 4, 4))
    b = a.at[0].set(1.0)
    c = 0.00054 * 4.0  # sqrt(16 elements)
    np.testing.assert_allclose(jax.jit(pseudo_huber)(a, b), [np.sqrt(16 + c**2) - c, 0.0], rtol=1e-6)
    np.testing.assert_allclose(squared_error(a, b), [16.0, 0.0])


def test_prior_and_interpolant():
    start, goal = jnp.array([[0.0, 0.0]]), jnp.array([[3.0, -6.0]])
    x1 = linear_prior(start, goal, 4, 1)
    np.testing.assert_allclose(x1[0, :, :2], [[0, 0], [1, -2], [2, -4], [3, -6]], atol=1e-6)
    np.testing.assert_allclose(x1[0, :, 2], 0.0)
    x0 = jnp.ones_like(x1)
    np.testing.assert_allclose(interpolate(x0, x1, jnp.array([0.25])), 0.75 * x0 + 0.25 * x1)


def test_preconditioning_limits():
    c_in, c_skip, c_out = preconditioning(jnp.array([0.0, 1.0]), 2.0, 3.0, 1.5)
    np.testing.assert_allclose(c_in, [1 / np.sqrt(2.0), 1 / np.sqrt(3.0)], rtol=1e-6)
    np.testing.assert_allclose(c_skip, [1.0, 1.5 / 3.0], rtol=1e-6)  # at t=1: Cov(x0, x1) / Var(x1)
    np.testing.assert_allclose(c_out[1], np.sqrt(2.0 - 1.5**2 / 3.0), rtol=1e-6)


def test_sinkhorn_recovers_identity_on_separated_batch():
    x = jnp.arange(6.0)[:, None] * 10.0
    y = x + 0.1
    cost = jnp.sum((x[:, None] - y[None]) ** 2, -1)
    plan = np.asarray(jax.jit(sinkhorn_plan)(cost))
    np.testing.assert_allclose(plan.sum(1), 1 / 6, rtol=1e-3)
    np.testing.assert_array_equal(plan.argmax(1), np.arange(6))
    assert np.diag(plan).sum() > 0.99


def test_pair_latents_matches_residual_directions():
    # Trajectories deviate from their priors along +e, the latents are a shuffled copy: OT un-shuffles them.
    rng = np.random.default_rng(0)
    resid = rng.normal(size=(8, 4, 2)).astype(np.float32) * 3
    base = rng.normal(size=(8, 4, 2)).astype(np.float32)
    perm = rng.permutation(8)
    eps = jnp.asarray(resid[perm])
    paired, _ = pair_latents(jnp.asarray(base + resid), jnp.asarray(base), eps, jax.random.PRNGKey(0))
    np.testing.assert_allclose(paired, resid, rtol=1e-5)


def test_control_loss_zero_for_orthogonal_columns_and_unbiased_otherwise():
    d = 6
    q, _ = np.linalg.qr(np.random.default_rng(0).normal(size=(d, d)))
    ortho = lambda e: e.reshape(e.shape[0], -1) @ jnp.asarray(q.T, jnp.float32)  # noqa: E731  J = Q
    eps = jnp.zeros((3, d))
    est = jax.jit(lambda k: control_orthogonality(ortho, eps, k))
    for i in range(5):
        np.testing.assert_allclose(est(jax.random.PRNGKey(i)), 0.0, atol=1e-9)
    m = np.random.default_rng(1).normal(size=(d, d)).astype(np.float32)
    lin = lambda e: e.reshape(e.shape[0], -1) @ jnp.asarray(m.T)  # noqa: E731  J = M
    a = m.T @ m
    exact = (a**2).sum() - (np.diag(a) ** 2).sum()
    keys = jax.random.split(jax.random.PRNGKey(0), 4000)
    draws = jax.vmap(lambda k: control_orthogonality(lin, jnp.zeros((1, d)), k)[0])(keys)
    assert float(draws.mean()) == pytest.approx(exact, rel=0.1)
    assert exact > 1.0


def test_normalized_control_loss_is_scale_free_and_zero_for_orthogonal_columns():
    d = 6
    q, _ = np.linalg.qr(np.random.default_rng(0).normal(size=(d, d)))
    m = np.random.default_rng(1).normal(size=(d, d)).astype(np.float32)
    linear = lambda mat: lambda e: e.reshape(e.shape[0], -1) @ jnp.asarray(mat.T, jnp.float32)  # noqa: E731
    eps, key = jnp.zeros((4, d)), jax.random.PRNGKey(3)
    np.testing.assert_allclose(control_orthogonality(linear(3.0 * q), eps, key, normalized=True), 0.0, atol=1e-9)
    small = control_orthogonality(linear(m), eps, key, normalized=True)
    large = control_orthogonality(linear(10.0 * m), eps, key, normalized=True)
    np.testing.assert_allclose(small, large, rtol=1e-3, atol=1e-9)  # a cosine: scaling J changes nothing
    assert float(small.max()) > 0.0 and float(small.max()) <= 1.0
    # The raw Eq. 14 estimate grows with the fourth power of the scale: shrinking J is its cheapest minimum.
    raw_small = control_orthogonality(linear(m), eps, key)
    raw_large = control_orthogonality(linear(10.0 * m), eps, key)
    np.testing.assert_allclose(raw_large, 1e4 * raw_small, rtol=1e-3)


class _Net:
    """A stand-in network that returns a fixed tensor, so that g's preconditioning can be checked exactly."""

    out_dim = 3

    def __init__(self, f):
        self.f = f

    def apply(self, params, x, t, s, cond):
        return self.f


def test_g_works_in_residual_coordinates_with_per_stride_stats():
    from mcplanner.gctm.model import GCTM, condition

    # obs_dim 2, act_dim 1; stride 1 and 4 get different per-channel statistics.
    var0 = ((0.01, 0.02, 0.5), (1.0, 2.0, 0.4))
    var1 = ((0.0025,) * 3, (0.0025,) * 3)
    cov01 = ((0.001, 0.0, 0.0), (0.0, 0.001, 0.0))
    f = jnp.full((2, 4, 3), 0.3)
    gctm = GCTM(_Net(f), 2, (1, 4), var0, var1, cov01, 0.05)
    start, goal = jnp.array([[0.0, 0.0], [1.0, 1.0]]), jnp.array([[3.0, 0.0], [1.0, -2.0]])
    cond = condition(start, goal, jnp.array([1, 4]))
    np.testing.assert_array_equal(gctm._stride_rows(cond), [0, 1])
    line = linear_prior(start, goal, 4, 1)
    x = line + 0.1
    t = jnp.array([1.0, 0.5])
    out = gctm.g(None, x, t, t, cond)
    for b in range(2):
        c_in, c_skip, c_out = preconditioning(t[b], jnp.array(var0[b]), jnp.array(var1[b]), jnp.array(cov01[b]))
        np.testing.assert_allclose(out[b], line[b] + c_skip * 0.1 + c_out * 0.3, rtol=1e-5)
    # Eq. 5 is unchanged by the change of coordinates.
    np.testing.assert_allclose(gctm.G(None, x, t, t, cond), x, rtol=1e-6)


def test_preconditioning_stats_per_stride_and_channel():
    from mcplanner.data.sampler import WindowSampler
    from mcplanner.training.components import preconditioning_stats

    rng = np.random.default_rng(0)
    steps = np.cumsum(rng.normal(size=(4000, 2)), 0).astype(np.float32)  # a random walk: residuals grow with stride
    terminals = np.zeros(4000, bool)
    terminals[999::1000] = True
    sampler = WindowSampler(steps, rng.uniform(-1, 1, (4000, 2)), terminals, 8, [1, 8])
    stats = preconditioning_stats(sampler, 0.05, np.random.default_rng(1), windows_per_stride=512)
    assert stats['strides'] == [1, 8]
    var0 = np.asarray(stats['var0'])
    assert var0.shape == (2, 4)
    assert (var0[1, :2] > 4 * var0[0, :2]).all()  # state residuals: stride 8 >> stride 1
    np.testing.assert_allclose(np.asarray(stats['var1']), 0.0025, rtol=0.1)  # only the latent is left in x1
    assert np.abs(np.asarray(stats['cov01'])).max() < 1e-3  # independent latent


def test_position_features_exact_values():
    from mcplanner.networks.embeddings import position_features

    f = np.asarray(position_features(jnp.array([[0.5, -0.25]]), 2))[0]
    r = np.sqrt(0.5)
    # x = 0.5: sin(pi/2), sin(pi), cos(pi/2), cos(pi); y = -0.25: sin(-pi/4), sin(-pi/2), cos(-pi/4), cos(-pi/2)
    np.testing.assert_allclose(f, [1, 0, 0, -1, -r, -1, r, 0], atol=1e-6)


def test_gctm_with_position_features_keeps_the_boundary_condition():
    """The extra inputs change what the network sees, not Eq. 5: G(x, t, t) = x, and g depends on x's xy."""
    from mcplanner import configs
    from mcplanner.gctm.model import make_gctm, uniform_stats

    mc = configs.apply_overrides(configs.load('tiny'), {'model.position_freqs': 3}).model
    gctm = make_gctm(mc, 2, 4, uniform_stats(mc.strides, 4))
    params = gctm.init(jax.random.PRNGKey(0), mc.horizon)
    first = jax.tree.leaves(params['params']['Conv_0'])
    assert any(p.shape[-2:] == (4 + 12, mc.width) for p in first)  # 4 channels + 2 dims x 3 freqs x (sin, cos)
    x = jax.random.normal(jax.random.PRNGKey(1), (3, mc.horizon, 4))
    t = jnp.full((3,), 0.7)
    cond = jnp.concatenate([x[:, 0, :2], x[:, -1, :2], jnp.full((3, 1), 0.4)], -1)
    np.testing.assert_allclose(gctm.G(params, x, t, t, cond), x, atol=1e-6)
    # The network's input is the scaled residual followed by the features of x_t's own xy.
    from mcplanner.networks.embeddings import position_features

    inp = gctm._net_input(x * 0.5, x)
    np.testing.assert_allclose(inp[..., :4], x * 0.5)
    np.testing.assert_allclose(inp[..., 4:], position_features(x[..., :2], 3), atol=1e-6)
