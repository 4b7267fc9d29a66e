"""A 1D convolution computed as one matmul over shifted copies of the input (im2col).

Same parameters as flax's nn.Conv (a module named Conv with 'kernel' [k, C_in, C_out] and 'bias' [C_out], the
same initializers), the same 'SAME' padding, the same outputs to float tolerance
(tests/test_networks.py). Why not nn.Conv: XLA's CPU convolution is about 2x slower than a matmul at the
planner's shapes (a few candidates x 32 keyframes x 32-64 channels), and the planner's decision is a chain of
such small calls; the matmul is also what the GPU's tensor cores are fastest at.
"""

import flax.linen as nn
import jax.numpy as jnp


def same_padding(length, kernel, stride):
    """(before, after) padding of a 'SAME' convolution, as XLA computes it: output length ceil(length/stride)."""
    out = -(-length // stride)
    total = max((out - 1) * stride + kernel - length, 0)
    return total // 2, total - total // 2


class Conv(nn.Module):
    """x [B, H, C_in] -> [B, ceil(H / stride), features]."""

    features: int
    kernel_size: tuple
    strides: tuple = (1,)
    kernel_init: nn.initializers.Initializer = nn.initializers.lecun_normal()
    bias_init: nn.initializers.Initializer = nn.initializers.zeros_init()

    @nn.compact
    def __call__(self, x):
        (k,), (stride,) = self.kernel_size, self.strides
        kernel = self.param('kernel', self.kernel_init, (k, x.shape[-1], self.features))
        bias = self.param('bias', self.bias_init, (self.features,))
        length = x.shape[1]
        out = -(-length // stride)
        padded = jnp.pad(x, ((0, 0), same_padding(length, k, stride), (0, 0)))
        # Column i holds the input under kernel tap i for every output position: [B, out, k * C_in].
        cols = jnp.concatenate([padded[:, i : i + stride * (out - 1) + 1 : stride] for i in range(k)], axis=-1)
        return cols @ kernel.reshape(k * x.shape[-1], self.features) + bias
