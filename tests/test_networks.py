"""The U-Net's contract: [B, H, D] in, [B, H, D] out, its last layer zero at initialization (so that G starts as
its skip term), and every time and condition input reaching the output."""

import jax
import jax.numpy as jnp
import numpy as np

from mcplanner.networks.unet import TemporalUNet


def test_unet_contract_and_zero_initialized_output():
    net = TemporalUNet(out_dim=4, width=8, channel_mults=(1, 2), emb_dim=16)
    b, h = 2, 16
    x = jax.random.normal(jax.random.PRNGKey(0), (b, h, 4))
    args = (x, jnp.full((b,), 0.7), jnp.full((b,), 0.2), jnp.ones((b, 5)))
    params = net.init(jax.random.PRNGKey(0), *args)
    out = jax.jit(net.apply)(params, *args)
    assert out.shape == (b, h, 4)
    np.testing.assert_array_equal(out, 0.0)
    bumped = jax.tree.map(lambda a: a + 0.01 * jnp.cos(jnp.arange(a.size).reshape(a.shape)), params)
    base = net.apply(bumped, *args)
    assert np.all(np.isfinite(base)) and np.abs(base).max() > 0
    # Each of x, t, s and the condition changes the output.
    for i, other in enumerate((x + 1.0, jnp.full((b,), 0.3), jnp.full((b,), 0.9), jnp.zeros((b, 5)))):
        changed = list(args)
        changed[i] = other
        assert np.abs(net.apply(bumped, *changed) - base).max() > 1e-4, f'input {i} does not reach the output'
