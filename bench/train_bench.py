"""Training cost: MCPlanner update vs a plain flow-matching update on the same network, side by side.

    python bench/train_bench.py [--configs cpu paper] [--out docs/results/train_bench.json]

Prints steps/s for each config, FLOPs per update (XLA cost analysis), the fraction of this machine's measured
float32 matmul peak, the MCPlanner / FM update-cost ratio, what each part of the update costs (the ms saved
by dropping it: OT pairing, L_MS, L_ctrl, L_FM; timed interleaved with the full update), and the core's cost
(L_FM + L_GCTM with its teacher, no L_MS, L_ctrl or pairing) as a multiple of FM's.
"""

import argparse
import dataclasses
import json
import sys
import time

import jax
import numpy as np

from mcplanner import configs, hardware
from mcplanner.gctm.model import make_gctm, uniform_stats
from mcplanner.methods.flow_matching import fm_update
from mcplanner.storage import write_json
from mcplanner.training.components import init_state
from mcplanner.training.update import step_grid, update

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import flops_of, matmul_peak_flops, synthetic_batches, time_calls  # noqa: E402

OBS_DIM, ACT_DIM = 2, 2  # pointmaze


# Each variant drops one part of the update; its saving against the full update is that part's cost.
WITHOUT = {
    'ot_pairing': {'ot': False},
    'ms_loss': {'use_ms': False},
    'ctrl_loss': {'use_ctrl': False},
    'fm_loss': {'lambda_fm': 0.0},
}
# The update's core: L_FM and L_GCTM with its EMA teacher (two forward-backward passes and three teacher forwards),
# the floor of Eq. 15's cost whatever L_MS, L_ctrl and the pairing cost.
CORE = {'use_ms': False, 'use_ctrl': False, 'ot': False}


def bench_config(name, repeats):
    config = configs.load(name)
    # The ratio compares generative-model updates; the critic (a separate small MLP) is timed on its own line.
    no_critic = dataclasses.replace(config, critic=dataclasses.replace(config.critic, enabled=False))
    # '+ critic' is the critic trained inside the update (critic.steps 0), whatever the named config does.
    alongside = dataclasses.replace(config, critic=dataclasses.replace(config.critic, enabled=True, steps=0))
    stats = uniform_stats(config.model.strides, OBS_DIM + ACT_DIM)
    gctm = make_gctm(config.model, OBS_DIM, OBS_DIM + ACT_DIM, stats)
    rng = np.random.default_rng(0)
    batch, goal_batch = synthetic_batches(
        rng, config.train.batch_size, config.model.horizon, OBS_DIM, ACT_DIM, config.model.strides
    )
    state_nc, tx = init_state(no_critic, gctm, OBS_DIM, ACT_DIM)
    state_c, _ = init_state(alongside, gctm, OBS_DIM, ACT_DIM)
    static = dict(gctm=gctm, tx=tx, train_config=config.train, act_dim=ACT_DIM)
    grid = step_grid(config.train, config.train.n0)
    key = jax.random.PRNGKey(0)
    fns = {
        'mcplanner': lambda: update(state_nc, batch, goal_batch, grid, critic_config=config.critic, **static)[1][
            'train/loss'
        ],
        'mcplanner+critic': lambda: update(state_c, batch, goal_batch, grid, critic_config=config.critic, **static)[1][
            'train/loss'
        ],
        'fm': lambda: fm_update(state_nc.params, state_nc.opt_state, batch, key, gctm=gctm, tx=tx, act_dim=ACT_DIM)[2],
    }

    def variant(change):  # the same update with train-config changes, timed in the same interleaved rounds
        tc = dataclasses.replace(config.train, **change)
        return lambda: update(
            state_nc, batch, goal_batch, grid, critic_config=config.critic, **{**static, 'train_config': tc}
        )[1]['train/loss']

    for part, change in WITHOUT.items():
        fns[f'without {part}'] = variant(change)
    fns['core'] = variant(CORE)
    seconds = time_calls(fns, repeats)
    core = seconds.pop('core')
    full = seconds['mcplanner']
    saved = {part: 1000 * (full - seconds.pop(f'without {part}')) for part in WITHOUT}
    flops_mc = flops_of(update, state_nc, batch, goal_batch, grid, critic_config=config.critic, **static)
    flops_fm = flops_of(fm_update, state_nc.params, state_nc.opt_state, batch, key, gctm=gctm, tx=tx, act_dim=ACT_DIM)
    return {
        'config': name,
        'batch_size': config.train.batch_size,
        'width': config.model.width,
        'horizon': config.model.horizon,
        'steps_per_s': {k: 1.0 / v for k, v in seconds.items()},
        'update_ms': {k: 1000 * v for k, v in seconds.items()},
        'update_cost_ratio_vs_fm': seconds['mcplanner'] / seconds['fm'],
        'core_update_ms': 1000 * core,
        'core_cost_ratio_vs_fm': core / seconds['fm'],
        'flops_per_update': {'mcplanner': flops_mc, 'fm': flops_fm},
        'flops_ratio_vs_fm': (flops_mc / flops_fm) if flops_mc and flops_fm else None,
        'term_costs': {'full_ms': 1000 * full, 'saved_ms_without': saved},
    }


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--configs', nargs='+', default=['cpu', 'paper'])
    p.add_argument('--repeats', type=int, default=10)
    p.add_argument('--out', default=None, help='write the results JSON here')
    p.add_argument(
        '--train-summary',
        default=None,
        help='a train_summary_*.json of a cpu-config run on PointMaze medium, whose measured minutes go into the JSON',
    )
    args = p.parse_args()
    t0 = time.time()
    peak = matmul_peak_flops()
    rows = [bench_config(name, args.repeats) for name in args.configs]
    for r in rows:
        achieved = (
            r['flops_per_update']['mcplanner'] * r['steps_per_s']['mcplanner']
            if r['flops_per_update']['mcplanner']
            else None
        )
        r['fraction_of_peak'] = achieved / peak if achieved else None
        print(
            f'{r["config"]:6s} MCPlanner {r["steps_per_s"]["mcplanner"]:7.1f} steps/s '
            f'(+critic {r["steps_per_s"]["mcplanner+critic"]:7.1f})  FM {r["steps_per_s"]["fm"]:7.1f} steps/s  '
            f'ratio {r["update_cost_ratio_vs_fm"]:.2f}x  FLOPs ratio {r["flops_ratio_vs_fm"] or float("nan"):.2f}x  '
            f'{(r["flops_per_update"]["mcplanner"] or 0) / 1e9:.3f} GFLOP/update  '
            f'{100 * (r["fraction_of_peak"] or 0):.1f}% of peak'
        )
        saved = ', '.join(f'{k} {v:.1f}' for k, v in r['term_costs']['saved_ms_without'].items())
        print(f'       ms saved per update without: {saved} (of {r["term_costs"]["full_ms"]:.1f})')
        print(
            f'       core (L_FM + L_GCTM with its teacher) {r["core_update_ms"]:.1f} ms: '
            f'{r["core_cost_ratio_vs_fm"]:.2f}x FM'
        )
    print(f'measured float32 matmul peak: {peak / 1e9:.1f} GFLOP/s')
    out = {
        **hardware.provenance(),
        'matmul_peak_gflops': peak / 1e9,
        'configs': {r['config']: r for r in rows},
        'wall_s': round(time.time() - t0, 1),
    }
    main_row = out['configs'].get('cpu', rows[0])
    out['update_cost_ratio_vs_fm'] = main_row['update_cost_ratio_vs_fm']
    out['fraction_of_peak'] = main_row['fraction_of_peak']
    if args.train_summary:
        with open(args.train_summary) as f:
            run = json.load(f)
        out['cpu_config_train_minutes_pointmaze_medium'] = run['minutes_this_call']
        out['cpu_config_train_run'] = run
    if args.out:
        write_json(args.out, out)
    else:
        print(json.dumps(out, indent=2))


if __name__ == '__main__':
    main()
