"""The U-Net's contract: [B, H, D] in, [B, H, D] out, its last layer zero at initialization (so that G starts as
its skip term), and every time and condition input reaching the output."""

import jax
import jax.numpy as jnp
import numpy as np

from mcplanner.networks.unet import TemporalUNet


def _small_unet(**fields):
    """The U-Net these tests build: 4 channels, width 8, two levels."""
    return TemporalUNet(out_dim=4, width=8, channel_mults=(1, 2), emb_dim=16, **fields)


def _unet_inputs():
    """(x [2, 16, 4], t, s, cond) for _small_unet."""
    return jax.random.normal(jax.random.PRNGKey(0), (2, 16, 4)), jnp.ones(2), jnp.full(2, 0.5), jnp.ones((2, 5))


def _bumped(params, scale):
    """params moved off their initialization by a fixed pattern (the zero-initialized output layer included)."""
    return jax.tree.map(lambda a: a + scale * jnp.cos(jnp.arange(a.size).reshape(a.shape)), params)


def test_unet_contract_and_zero_initialized_output():
    net = _small_unet()
    b, h = 2, 16
    x = jax.random.normal(jax.random.PRNGKey(0), (b, h, 4))
    args = (x, jnp.full((b,), 0.7), jnp.full((b,), 0.2), jnp.ones((b, 5)))
    params = net.init(jax.random.PRNGKey(0), *args)
    out = jax.jit(net.apply)(params, *args)
    assert out.shape == (b, h, 4)
    np.testing.assert_array_equal(out, 0.0)
    bumped = _bumped(params, 0.01)
    base = net.apply(bumped, *args)
    assert np.all(np.isfinite(base)) and np.abs(base).max() > 0
    # Each of x, t, s and the condition changes the output.
    for i, other in enumerate((x + 1.0, jnp.full((b,), 0.3), jnp.full((b,), 0.9), jnp.zeros((b, 5)))):
        changed = list(args)
        changed[i] = other
        assert np.abs(net.apply(bumped, *changed) - base).max() > 1e-4, f'input {i} does not reach the output'


def test_group_norm_equals_flax_group_norm_with_its_parameters():
    """The U-Net's GroupNorm (group sums as matrix products) is flax.linen.GroupNorm: the same parameter tree, and
    to float tolerance the same outputs and gradients, for random inputs, scales and biases."""
    import flax.linen as nn

    from mcplanner.networks.group_norm import GroupNorm

    x = 3.0 + 2.0 * jax.random.normal(jax.random.PRNGKey(1), (3, 8, 12))
    ours, theirs = GroupNorm(num_groups=4), nn.GroupNorm(num_groups=4)
    params = theirs.init(jax.random.PRNGKey(0), x)
    assert jax.tree.structure(ours.init(jax.random.PRNGKey(0), x)) == jax.tree.structure(params)
    params = jax.tree.map(lambda a: a + jax.random.normal(jax.random.PRNGKey(2), a.shape), params)
    np.testing.assert_allclose(ours.apply(params, x), theirs.apply(params, x), atol=1e-5)
    # Each group of 3 channels has mean 0 and variance 1 over (H, its channels) before the affine map.
    unit = {'params': {'scale': jnp.ones(12), 'bias': jnp.zeros(12)}}
    groups = ours.apply(unit, x).reshape(3, 8, 4, 3)
    np.testing.assert_allclose(groups.mean(axis=(1, 3)), 0.0, atol=1e-5)
    np.testing.assert_allclose(groups.var(axis=(1, 3)), 1.0, atol=1e-4)
    loss = lambda module: lambda p, x: jnp.sum(jnp.sin(module.apply(p, x)))  # noqa: E731
    ours_grads = jax.tree.leaves(jax.grad(loss(ours), argnums=(0, 1))(params, x))
    theirs_grads = jax.tree.leaves(jax.grad(loss(theirs), argnums=(0, 1))(params, x))
    assert len(ours_grads) == len(theirs_grads) == 3  # scale, bias and the input
    for u, v in zip(ours_grads, theirs_grads, strict=True):
        np.testing.assert_allclose(u, v, atol=1e-4)


def test_unet_loads_parameters_of_the_flax_group_norm_unet():
    """Checkpoints written with flax.linen.GroupNorm in the U-Net load and give the same outputs: the normalization
    layers keep its names and shapes."""
    import flax.linen as nn

    net, flax_net = _small_unet(), _small_unet(norm=nn.GroupNorm)
    args = _unet_inputs()
    flax_params = _bumped(flax_net.init(jax.random.PRNGKey(0), *args), 0.1)
    assert jax.tree.structure(net.init(jax.random.PRNGKey(0), *args)) == jax.tree.structure(flax_params)
    assert 'GroupNorm_0' in flax_params['params']['ResBlock_0']
    np.testing.assert_allclose(net.apply(flax_params, *args), flax_net.apply(flax_params, *args), atol=1e-4)


def test_group_norm_refuses_channels_that_do_not_split():
    from mcplanner.networks.group_norm import GroupNorm

    with np.testing.assert_raises_regex(ValueError, '6 channels do not split into 4 groups'):
        GroupNorm(num_groups=4).init(jax.random.PRNGKey(0), jnp.zeros((1, 2, 6)))


def test_norm_bench_swaps_only_the_normalization():
    """bench/norm_bench.py's flax variant is the same U-Net with flax.linen.GroupNorm (the same outputs for the same
    parameters), its 'none' variant differs, and the U-Net's default stays the project's GroupNorm."""
    import os
    import sys

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'bench'))
    import norm_bench
    from mcplanner.networks import group_norm

    ours = _small_unet()
    args = _unet_inputs()
    params = _bumped(ours.init(jax.random.PRNGKey(0), *args), 0.1)
    flax_net, bare = (ours.clone(norm=norm_bench.NORMS[kind]) for kind in ('flax', 'none'))
    np.testing.assert_allclose(flax_net.apply(params, *args), ours.apply(params, *args), atol=1e-4)
    assert np.abs(bare.apply(params, *args) - ours.apply(params, *args)).max() > 1e-2
    assert ours.norm is group_norm.GroupNorm
