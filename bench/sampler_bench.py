"""Trajectory-window sampler throughput (batches/s), vectorized vs a per-sample Python loop, side by side.

python bench/sampler_bench.py [--dataset pointmaze-medium-navigate-v0] [--out docs/results/sampler_bench.json]
"""

import argparse
import time

import numpy as np

from mcplanner import hardware
from mcplanner.data import files
from mcplanner.data.sampler import WindowSampler
from mcplanner.storage import write_json


def loop_sample(sampler, rng, batch_size):
    """The naive reference: one window at a time in Python (same distribution, same output)."""
    out = []
    for _ in range(batch_size):
        w = rng.integers(len(sampler.strides))
        valid = sampler._valid_starts[w]
        start = valid[rng.integers(len(valid))]
        out.append(sampler.windows(np.array([start]), np.array([sampler.strides[w]])))
    return out


def rate(fn, seconds=3.0):
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        fn()
        n += 1
    return n / (time.perf_counter() - t0)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--dataset', default='pointmaze-medium-navigate-v0')
    p.add_argument('--dataset-dir', default=None)
    p.add_argument('--batch-size', type=int, default=64)
    p.add_argument('--horizon', type=int, default=32)
    p.add_argument('--strides', type=int, nargs='+', default=[1, 2, 4, 8, 16])
    p.add_argument('--out', default=None)
    args = p.parse_args()
    train, _ = files.load_pair(args.dataset, args.dataset_dir)
    sampler = WindowSampler(train['observations'], train['actions'], train['terminals'], args.horizon, args.strides)
    rng = np.random.default_rng(0)
    rates = {'vectorized': [], 'python_loop': []}
    for _ in range(3):  # interleaved rounds
        rates['vectorized'].append(rate(lambda: sampler.sample(rng, args.batch_size)))
        rates['python_loop'].append(rate(lambda: loop_sample(sampler, rng, args.batch_size)))
    med = {k: float(np.median(v)) for k, v in rates.items()}
    print(f'{args.dataset}: batch {args.batch_size}, H {args.horizon}, strides {sampler.strides}')
    print(f'  vectorized  {med["vectorized"]:9.1f} batches/s')
    speedup = med['vectorized'] / med['python_loop']
    print(f'  python loop {med["python_loop"]:9.1f} batches/s  (vectorized is {speedup:.1f}x)')
    out = {
        'dataset': args.dataset,
        'batch_size': args.batch_size,
        'horizon': args.horizon,
        'strides': sampler.strides,
        'batches_per_s': med['vectorized'],
        'batches_per_s_python_loop': med['python_loop'],
        'speedup_vs_loop': med['vectorized'] / med['python_loop'],
        **hardware.provenance(),
    }
    if args.out:
        write_json(args.out, out)


if __name__ == '__main__':
    main()
