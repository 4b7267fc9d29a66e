"""Training throughput against the number of devices: the `cpu` config's update, data-parallel over a
jax.sharding mesh (mcplanner/sharding.py), 1 and 2 devices, one process per row.

    python bench/scale_bench.py [--devices 1 2] [--config cpu] [--out docs/results/scale_bench.json]

On a CPU, each row beyond the first forces that many host devices (XLA_FLAGS=--xla_force_host_platform_device_count),
which share the machine's cores: the row measures the sharded path's overhead there, not a speed-up. On a machine
with several accelerators the rows use the real devices.
"""

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def measure(config_name, devices, repeats):
    """Runs in the child process: steps/s of the jitted update with the batch split over `devices` devices."""
    import jax
    import numpy as np

    from mcplanner import configs, sharding
    from mcplanner.gctm.model import make_gctm, uniform_stats
    from mcplanner.training.components import init_state
    from mcplanner.training.update import step_grid, update

    sys.path.insert(0, HERE)
    from common import synthetic_batches, time_calls

    obs_dim = act_dim = 2
    config = configs.load(config_name)
    config = dataclasses.replace(config, critic=dataclasses.replace(config.critic, enabled=False))
    mesh = sharding.make_mesh(devices)
    gctm = make_gctm(config.model, obs_dim, obs_dim + act_dim, uniform_stats(config.model.strides, obs_dim + act_dim))
    state, tx = init_state(config, gctm, obs_dim, act_dim)
    state = sharding.replicate(state, mesh)
    batch, goals = synthetic_batches(
        np.random.default_rng(0), config.train.batch_size, config.model.horizon, obs_dim, act_dim, config.model.strides
    )
    batch, goals = sharding.split((batch, goals), mesh)
    static = dict(gctm=gctm, tx=tx, train_config=config.train, critic_config=config.critic, act_dim=act_dim)
    grid = step_grid(config.train, config.train.n0)
    seconds = time_calls({'update': lambda: update(state, batch, goals, grid, **static)[1]['train/loss']}, repeats)
    return {'devices': mesh.size, 'platform': jax.default_backend(), 'steps_per_s': 1.0 / seconds['update']}


def run_row(config_name, devices, repeats):
    env = dict(os.environ)
    import jax

    if jax.default_backend() == 'cpu' and devices > 1:
        env['XLA_FLAGS'] = f'{env.get("XLA_FLAGS", "")} --xla_force_host_platform_device_count={devices}'.strip()
    code = (
        f'import sys, json; sys.path.insert(0, {HERE!r}); import scale_bench; '
        f'print("ROW", json.dumps(scale_bench.measure({config_name!r}, {devices}, {repeats})))'
    )
    done = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f'the {devices}-device row failed:\n{done.stderr[-3000:]}')
    line = next(ln for ln in done.stdout.splitlines() if ln.startswith('ROW '))
    return json.loads(line[4:])


def main():
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--devices', type=int, nargs='+', default=[1, 2])
    p.add_argument('--config', default='cpu')
    p.add_argument('--repeats', type=int, default=5)
    p.add_argument('--out', default=None)
    args = p.parse_args()
    sys.path.insert(0, os.path.join(HERE, '..', 'src'))
    from mcplanner import hardware
    from mcplanner.storage import write_json

    t0 = time.time()
    rows = [run_row(args.config, n, args.repeats) for n in args.devices]
    for row in rows:
        print(f'{row["devices"]} {row["platform"]} device(s): {row["steps_per_s"]:.2f} steps/s')
    result = {'config': args.config, 'rows': rows, 'wall_minutes': round((time.time() - t0) / 60, 2)}
    result.update(hardware.provenance())
    if args.out:
        write_json(args.out, result)


if __name__ == '__main__':
    main()
