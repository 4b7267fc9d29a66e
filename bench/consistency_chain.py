"""How far the consistency map G(x_t, t, 0) has learned, time by time, on a trained run's validation windows.

    python bench/consistency_chain.py --checkpoint runs/pointmaze-medium-navigate-v0/cpu-seed0 [--out FILE]

For each stride: the mean squared error against the data trajectory x0 (normalized units, states and actions
apart) of the straight-line prior, of the one-jump map G(x_t, t, 0) from x_t = (1 - t) x0 + t x1, and of the
denoiser g(x_t, t, t), for t from 0.3 to 1. At t = 1 there is no data in x_t: G(x1, 1, 0) is what the planner
uses, and a map that ignores the latent collapses to one plan per query (the `spread` column: the std of
G(x1, 1, 0) over latents, per element, against the data's own std around the line).
"""

import sys

import jax
import jax.numpy as jnp
import numpy as np

from mcplanner import hardware
from mcplanner.data import files
from mcplanner.data.sampler import WindowSampler
from mcplanner.gctm.model import condition
from mcplanner.storage import write_json
from mcplanner.training.components import load_trained

TIMES = (0.3, 0.6, 0.8, 0.9, 0.95, 0.98, 1.0)

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import validation_parser  # noqa: E402


def main():
    p = validation_parser(__doc__, queries=512)
    args = p.parse_args()
    tm = load_trained(args.checkpoint, args.step)
    _, val = files.load_pair(tm.dataset, args.dataset_dir or tm.dataset_dir)
    cfg = tm.config.model
    sampler = WindowSampler(
        val['observations'], val['actions'], val['terminals'], cfg.horizon, cfg.strides, tm.normalizer
    )
    rng = np.random.default_rng(0)
    od, b = tm.obs_dim, args.queries
    mse = (
        lambda a, x0: {
            'states': float(((a - x0)[..., :od] ** 2).mean()),  # noqa: E731
            'actions': float(((a - x0)[..., od:] ** 2).mean()),
        }
    )
    out = {'checkpoint': args.checkpoint, 'step': tm.step, 'dataset': tm.dataset, 'by_stride': {}}
    for k in sampler.strides:
        wb = sampler.sample_at_stride(rng, k, b)
        x0 = np.concatenate([wb.states, wb.actions], -1)
        cond = condition(jnp.asarray(wb.start), jnp.asarray(wb.goal), jnp.asarray(wb.stride))
        line = np.asarray(tm.gctm.line(cond, cfg.horizon))
        eps = cfg.prior_sigma * np.asarray(jax.random.normal(jax.random.PRNGKey(k), x0.shape))
        x1 = line + eps
        row = {'prior': mse(line, x0), 'G(x_t,t,0)': {}, 'g(x_t,t,t)': {}}
        for t in TIMES:
            x_t = jnp.asarray((1 - t) * x0 + t * x1)
            tt = jnp.full(b, t)
            row['G(x_t,t,0)'][str(t)] = mse(np.asarray(tm.gctm.G(tm.params, x_t, tt, jnp.zeros(b), cond)), x0)
            row['g(x_t,t,t)'][str(t)] = mse(np.asarray(tm.gctm.g(tm.params, x_t, tt, tt, cond)), x0)
        # Spread over latents: 8 latents for the first 64 queries.
        q = min(64, b)
        reps = np.repeat(line[:q], 8, 0) + cfg.prior_sigma * np.asarray(
            jax.random.normal(jax.random.PRNGKey(100 + k), (8 * q,) + x0.shape[1:])
        )
        plans = np.asarray(
            tm.gctm.G(tm.params, jnp.asarray(reps), jnp.ones(8 * q), jnp.zeros(8 * q), jnp.repeat(cond[:q], 8, 0))
        ).reshape(q, 8, *x0.shape[1:])
        row['spread_G(x1,1,0)'] = float(plans.std(1).mean())
        row['spread_data_around_line'] = float((x0 - line).std(0).mean())
        out['by_stride'][str(k)] = row
        g1 = row['G(x_t,t,0)']
        print(
            f'stride {k:2d}: prior {row["prior"]["states"]:.4f}/{row["prior"]["actions"]:.4f}  '
            + '  '.join(f't={t}: {g1[str(t)]["states"]:.4f}/{g1[str(t)]["actions"]:.4f}' for t in TIMES)
            + f'  spread {row["spread_G(x1,1,0)"]:.3f} (data {row["spread_data_around_line"]:.3f})'
        )
    out.update(hardware.provenance())
    if args.out:
        write_json(args.out, out)


if __name__ == '__main__':
    main()
