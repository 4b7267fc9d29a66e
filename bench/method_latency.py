"""One two-level decision per method, side by side in one run: each method with its own planner choices in the
`cpu` config (configs.METHOD_DEFAULTS and cpu.json's "methods": MCPlanner N 16, K 5, r 2; Diffuser and DD one
sample of planner.sample_steps Euler steps, DD's guided; DiffuserLite 64 candidates of 3 steps; DV one jumpy level
of 50 candidates), for one query and for a batch of 16, no routing. A state-only method's inverse-dynamics actions
are part of its decision.

    python bench/method_latency.py [--config cpu] [--out docs/results/latency_methods.json]

Latency is shape-bound, so the networks are freshly initialized (no checkpoint needed); all timed round-robin.
"""

import argparse
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from mcplanner import configs, hardware
from mcplanner.planners.decision import decide
from mcplanner.storage import write_json

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import fresh_planner, time_calls  # noqa: E402

OBS, ACT = 2, 2
BATCHES = (1, 16)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--config', default='cpu', choices=configs.NAMED)
    p.add_argument('--out', default=None)
    args = p.parse_args()
    t0 = time.time()
    key = jax.random.PRNGKey(0)
    fns, settings = {}, {}
    for method in configs.Method:
        planner = fresh_planner(args.config, method, OBS, ACT)
        pc, coarsest = planner.config, max(planner.strides)
        settings[method.value] = {
            'num_candidates': pc.num_candidates,
            'refine_steps': pc.refine_steps,
            'sample_steps': pc.sample_steps if method != configs.Method.MCPLANNER else None,
            'dense_stride': pc.dense_stride,
        }
        for b in BATCHES:
            r = np.random.default_rng(b)
            s, g = (jnp.asarray(r.normal(size=(b, OBS)), jnp.float32) for _ in range(2))
            # Both levels plan: the coarse level at the largest stride, then the dense one to its subgoal.
            fns[f'{method}_b{b}'] = lambda p=planner, s=s, g=g, k=coarsest: (
                decide(p, s, g, key, force_stride=k).dense.actions
            )
    ms = {k: 1000 * v for k, v in time_calls(fns, repeats=3, rounds=5).items()}
    mc = ms['mcplanner_b1']
    methods = {
        m: {'ms_b1': ms[f'{m}_b1'], 'ms_b16': ms[f'{m}_b16'], 'ratio_to_mcplanner': ms[f'{m}_b1'] / mc, **settings[m]}
        for m in settings
    }
    for m, row in methods.items():
        print(
            f'{m:10s} {row["ms_b1"]:9.2f} ms (1 query)  {row["ms_b16"]:9.2f} ms (16)  {row["ratio_to_mcplanner"]:.1f}x'
        )
    out = {**hardware.provenance(), 'config': args.config, 'methods': methods, 'wall_s': round(time.time() - t0, 1)}
    if args.out:
        write_json(args.out, out)


if __name__ == '__main__':
    main()
