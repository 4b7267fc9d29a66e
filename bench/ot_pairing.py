"""What the conditional OT pairing changes on real batches: transport cost against random pairing ("w/o OT").

    python bench/ot_pairing.py [--dataset pointmaze-medium-navigate-v0] [--config cpu] [--batches 50] [--out FILE]

Draws training batches as `mcplanner train` does (all strides mixed, normalized), pairs each batch's latents
with its trajectories by Sinkhorn (gctm/coupling.py, the config's epsilon and iterations) or at random, and
reports E||x0 - x1||^2 over the batch, in total and per stride, plus the cosine between each trajectory's
deviation from its straight line and its latent (0 on average for random pairs). Times the pairing too.
"""

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

from mcplanner import configs, hardware
from mcplanner.data import files
from mcplanner.data.sampler import WindowSampler
from mcplanner.gctm.coupling import pair_latents
from mcplanner.gctm.prior import linear_prior
from mcplanner.storage import write_json


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--dataset', default='pointmaze-medium-navigate-v0')
    p.add_argument('--config', default='cpu')
    p.add_argument('--batches', type=int, default=50)
    p.add_argument('--dataset-dir', default=None)
    p.add_argument('--out', default=None)
    args = p.parse_args()
    config = configs.load(args.config)
    tc, mc = config.train, config.model
    train, _ = files.load_pair(args.dataset, args.dataset_dir)
    sampler = WindowSampler(train['observations'], train['actions'], train['terminals'], mc.horizon, mc.strides)
    pair = jax.jit(lambda x0, base, eps, key: pair_latents(x0, base, eps, key, tc.ot_epsilon, tc.ot_iterations)[0])
    rng = np.random.default_rng(0)
    costs = {'ot': [], 'random': []}
    cosines = {'ot': [], 'random': []}
    by_stride = {int(k): {'ot': [], 'random': []} for k in sampler.strides}
    seconds = 0.0
    for i in range(args.batches):
        wb = sampler.sample(rng, tc.batch_size)
        x0 = jnp.asarray(np.concatenate([wb.states, wb.actions], -1))
        base = linear_prior(jnp.asarray(wb.start), jnp.asarray(wb.goal), mc.horizon, wb.actions.shape[-1])
        eps = mc.prior_sigma * jax.random.normal(jax.random.PRNGKey(i), x0.shape)
        t0 = time.perf_counter()
        paired = jax.block_until_ready(pair(x0, base, eps, jax.random.PRNGKey(10_000 + i)))
        seconds += time.perf_counter() - t0 if i else 0.0  # the first call compiles
        resid = np.asarray(x0 - base).reshape(len(x0), -1)
        for name, e in (('ot', np.asarray(paired)), ('random', np.asarray(eps))):
            e = e.reshape(len(x0), -1)
            per = np.sum((resid - e) ** 2, 1) / resid.shape[1]
            costs[name].append(per.mean())
            cos = np.sum(resid * e, 1) / (np.linalg.norm(resid, axis=1) * np.linalg.norm(e, axis=1) + 1e-12)
            cosines[name].append(cos.mean())
            for k in by_stride:
                mask = wb.stride == k
                if mask.any():
                    by_stride[k][name].append(per[mask].mean())
    out = {
        'dataset': args.dataset,
        'config': args.config,
        'batches': args.batches,
        'batch_size': tc.batch_size,
        'transport_cost_ot': float(np.mean(costs['ot'])),
        'transport_cost_random': float(np.mean(costs['random'])),
        'cosine_residual_latent_ot': float(np.mean(cosines['ot'])),
        'cosine_residual_latent_random': float(np.mean(cosines['random'])),
        'transport_cost_by_stride': {
            k: {n: float(np.mean(v)) for n, v in d.items()} for k, d in by_stride.items() if d['ot']
        },
        'ms_per_pairing': 1000.0 * seconds / max(args.batches - 1, 1),
        **hardware.provenance(),
    }
    print(
        f'transport cost E||x0 - x1||^2 per element: OT {out["transport_cost_ot"]:.5f}, random '
        f'{out["transport_cost_random"]:.5f}; cosine(residual, latent): OT {out["cosine_residual_latent_ot"]:.3f}, '
        f'random {out["cosine_residual_latent_random"]:.3f}; {out["ms_per_pairing"]:.2f} ms per pairing'
    )
    for k, d in out['transport_cost_by_stride'].items():
        print(f'  stride {k:2d}: OT {d["ot"]:.5f}  random {d["random"]:.5f}')
    if args.out:
        write_json(args.out, out)


if __name__ == '__main__':
    main()
