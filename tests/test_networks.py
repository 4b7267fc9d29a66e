"""The networks' contracts: the matmul convolution equals flax's nn.Conv (parameters, initial values and
outputs), and the U-Net maps [B, H, D] to [B, H, D] with its zero-initialized last layer."""

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mcplanner.networks.conv import Conv, same_padding
from mcplanner.networks.unet import TemporalUNet


@pytest.mark.parametrize(
    'length, kernel, stride', [(32, 5, 1), (32, 3, 2), (16, 3, 2), (9, 3, 2), (8, 1, 1), (7, 5, 1), (4, 3, 1)]
)
def test_conv_equals_flax_conv(length, kernel, stride):
    x = jax.random.normal(jax.random.PRNGKey(1), (3, length, 6))
    ours, flax_conv = Conv(10, (kernel,), strides=(stride,)), nn.Conv(10, (kernel,), strides=(stride,))
    key = jax.random.PRNGKey(0)
    p_ours, p_flax = ours.init(key, x), flax_conv.init(key, x)
    # Same tree and the same initial values: checkpoints of either restore into the other.
    assert jax.tree.structure(p_ours) == jax.tree.structure(p_flax)
    jax.tree.map(np.testing.assert_array_equal, p_ours, p_flax)
    # A non-zero bias, so that padding and bias are both checked.
    p = jax.tree.map(lambda a: a + 0.1, p_flax)
    out = jax.jit(ours.apply)(p, x)
    assert out.shape == (3, -(-length // stride), 10)
    np.testing.assert_allclose(out, flax_conv.apply(p, x), rtol=1e-5, atol=1e-5)


def test_same_padding_matches_xla():
    assert same_padding(32, 5, 1) == (2, 2)
    assert same_padding(32, 3, 2) == (0, 1)  # XLA puts the odd pad after
    assert same_padding(9, 3, 2) == (1, 1)
    assert same_padding(8, 1, 1) == (0, 0)


def test_unet_contract_and_zero_initialized_output():
    net = TemporalUNet(out_dim=4, width=8, channel_mults=(1, 2), emb_dim=16)
    b, h = 2, 16
    x = jax.random.normal(jax.random.PRNGKey(0), (b, h, 4))
    args = (x, jnp.full((b,), 0.7), jnp.full((b,), 0.2), jnp.ones((b, 5)))
    params = net.init(jax.random.PRNGKey(0), *args)
    out = jax.jit(net.apply)(params, *args)
    assert out.shape == (b, h, 4)
    np.testing.assert_array_equal(out, 0.0)  # the last conv starts at zero: G starts as the identity skip
    bumped = jax.tree.map(lambda a: a + 0.01, params)
    assert np.all(np.isfinite(net.apply(bumped, *args))) and np.abs(net.apply(bumped, *args)).max() > 0


def test_unet_with_matmul_convolutions_is_the_same_function():
    net = TemporalUNet(out_dim=4, width=8, channel_mults=(1, 2, 2), emb_dim=16)
    fast = net.clone(conv_as_matmul=True)
    b, h = 3, 32
    x = jax.random.normal(jax.random.PRNGKey(0), (b, h, 4))
    args = (x, jnp.full((b,), 0.7), jnp.full((b,), 0.2), jnp.ones((b, 5)))
    params = net.init(jax.random.PRNGKey(0), *args)
    assert jax.tree.structure(fast.init(jax.random.PRNGKey(0), *args)) == jax.tree.structure(params)
    params = jax.tree.map(lambda a: a + 0.05 * jnp.sin(jnp.arange(a.size).reshape(a.shape)), params)
    np.testing.assert_allclose(fast.apply(params, *args), net.apply(params, *args), rtol=1e-4, atol=1e-5)
    # The planner's refinement differentiates w.r.t. the input: the same gradient.
    grad = lambda n: jax.grad(lambda x: jnp.sum(n.apply(params, x, *args[1:])[:, -1] ** 2))(x)  # noqa: E731
    np.testing.assert_allclose(grad(fast), grad(net), rtol=1e-4, atol=1e-5)
