"""The U-Net's group normalization: networks/group_norm.GroupNorm against flax.linen.GroupNorm, side by side.

    python bench/norm_bench.py [--configs cpu [paper]] [--out docs/results/norm_bench.json]

The same freshly initialized networks (the parameters are interchangeable) timed round-robin in one run, with
each normalization: the U-Net's forward pass at the planner's batch (N candidates of one query), its gradient
with respect to the input (what refinement takes) and with respect to the parameters (what training takes,
at the config's batch size), and the two-level decision for one query without routing (N 16, K 5, r 2: the
config's planner on bench/plan_bench.py's freshly initialized networks). Also the share of the forward pass that
normalization takes, from a U-Net with it removed.
"""

import argparse
import dataclasses
import sys
import time

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from mcplanner import configs, hardware
from mcplanner.planners.decision import decide
from mcplanner.storage import write_json

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import fresh_planner, time_calls  # noqa: E402


class _Identity(nn.Module):
    num_groups: int

    def __call__(self, x):
        return x


NORMS = {'flax': nn.GroupNorm, 'none': _Identity}  # beside the U-Net's own (networks/group_norm.GroupNorm)


def bench(name, repeats):
    config = configs.load(name)
    base = fresh_planner(name)
    gctm = base.model.gctm
    r = np.random.default_rng(0)
    key = jax.random.PRNGKey(0)
    fns = {}
    for kind in ('ours', 'flax', 'none'):
        net = gctm.net if kind == 'ours' else gctm.net.clone(norm=NORMS[kind])
        planner = base.replace(model=dataclasses.replace(base.model, gctm=dataclasses.replace(gctm, net=net)))
        for label, b in (('plan', base.config.num_candidates), ('train', config.train.batch_size)):
            x = jnp.asarray(r.normal(size=(b, config.model.horizon, net.out_dim)), jnp.float32)
            t, s, c = jnp.ones(b), jnp.zeros(b), jnp.asarray(r.normal(size=(b, 5)), jnp.float32)
            if label == 'plan':
                fwd = jax.jit(net.apply)
                fns[f'{kind}_forward_b{b}'] = lambda f=fwd, x=x, t=t, s=s, c=c: f(base.params, x, t, s, c)
                gx = jax.jit(jax.grad(lambda x, p, t, s, c, n=net: jnp.sum(n.apply(p, x, t, s, c) ** 2)))
                fns[f'{kind}_input_grad_b{b}'] = lambda f=gx, x=x, t=t, s=s, c=c: f(x, base.params, t, s, c)
            else:
                gp = jax.jit(jax.grad(lambda p, x, t, s, c, n=net: jnp.sum(n.apply(p, x, t, s, c) ** 2)))
                fns[f'{kind}_param_grad_b{b}'] = lambda f=gp, x=x, t=t, s=s, c=c: f(base.params, x, t, s, c)
        if kind != 'none':
            start, goal = (jnp.asarray(r.normal(size=(1, 2)), jnp.float32) for _ in range(2))
            fns[f'{kind}_decision_b1'] = lambda p=planner, s=start, g=goal: decide(p, s, g, key).dense.actions
    ms = {k: 1000 * v for k, v in time_calls(fns, repeats=repeats, rounds=7).items()}
    n, bt = base.config.num_candidates, config.train.batch_size
    keys = (f'forward_b{n}', f'input_grad_b{n}', f'param_grad_b{bt}', 'decision_b1')
    return {
        'config': name,
        'latency_ms': ms,
        'speedup_over_flax': {k: ms[f'flax_{k}'] / ms[f'ours_{k}'] for k in keys},
        'norm_share_of_forward_flax': 1.0 - ms[f'none_forward_b{n}'] / ms[f'flax_forward_b{n}'],
        'norm_share_of_forward_ours': 1.0 - ms[f'none_forward_b{n}'] / ms[f'ours_forward_b{n}'],
    }


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--configs', nargs='+', default=['cpu'])
    p.add_argument('--repeats', type=int, default=20)
    p.add_argument('--out', default=None)
    args = p.parse_args()
    t0 = time.time()
    rows = {name: bench(name, args.repeats) for name in args.configs}
    for r in rows.values():
        cells = ', '.join(f'{k} {v:.2f}x' for k, v in r['speedup_over_flax'].items())
        print(
            f'{r["config"]}: ours over flax.linen.GroupNorm: {cells}; normalization takes '
            f"{100 * r['norm_share_of_forward_flax']:.0f}% of the forward pass with flax's, "
            f'{100 * r["norm_share_of_forward_ours"]:.0f}% with ours'
        )
    if args.out:
        write_json(args.out, {**hardware.provenance(), 'configs': rows, 'wall_s': round(time.time() - t0, 1)})


if __name__ == '__main__':
    main()
