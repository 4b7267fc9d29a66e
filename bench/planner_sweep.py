"""Closed-loop success as a function of the planner's N (candidates), K (coarse times), r (refinement steps) and,
with `--axes replan_every`, the environment steps between decisions.

    python bench/planner_sweep.py --checkpoint RUN [RUN ...] [--episodes 10] [--axes ...] [--planning paper|cpu]
                                  [--out docs/results/X.json]

One axis at a time around the planner and routing the first run trained with (with `--planning NAME`: that named
config's, with its presets for the run's dataset; `--planning paper`: the paper's Alg. 2 without routing, as
`mcplanner eval --planning paper` plans; plus any --set): N in 1 4 16 32, K
in 2 5 10, r in 0 2 4 (the default axes), the replanning interval in 1 2 4 8 16, each evaluated on tasks 1-5 with
the same episodes (same env seeds) and the same trained runs. K only moves the plan when candidates are scored on
the chain (planner.endpoint = chain: the plan is G(G(x1, 1, t_{K-1}), t_{K-1}, 0)); with the jump it changes only
the pictures, so the K axis is always run on the chain. Writes the JSON (success and mean episode length per
setting) after every setting, so that the same command after a kill evaluates only the settings it lacks, and at
the end a PNG with one panel per axis.
"""

import argparse
import dataclasses
import json
import time

import numpy as np

from mcplanner import configs, hardware
from mcplanner.errors import UserError
from mcplanner.evaluation.protocol import evaluate
from mcplanner.storage import read_json, write_json
from mcplanner.training.components import load_trained

AXES = {
    'num_candidates': (1, 4, 16, 32),
    'coarse_times': (2, 5, 10),
    'refine_steps': (0, 2, 4),
    'replan_every': (1, 2, 4, 8, 16),
}
DEFAULT_AXES = ('num_candidates', 'coarse_times', 'refine_steps')
LABELS = {'num_candidates': 'N', 'coarse_times': 'K (chain)', 'refine_steps': 'r', 'replan_every': 'steps per decision'}


def coarse_grid(k):
    """K evenly spaced coarse times ending at 0: K 5 gives the default (0.8, 0.6, 0.4, 0.2, 0.0)."""
    return tuple(float(round(1.0 - (i + 1) / k, 6)) for i in range(k))


def setting(base, axis, value):
    """The Config `base` with its planner moved to `value` on `axis`."""
    if axis == 'coarse_times':
        pc = dataclasses.replace(base.planner, coarse_times=coarse_grid(value), endpoint=configs.Endpoint.CHAIN)
    else:
        pc = dataclasses.replace(base.planner, **{axis: value})
    return dataclasses.replace(base, planner=pc)


def plot(path, rows, axes_run):
    import matplotlib.pyplot as plt

    from mcplanner.evaluation.plots import save_png

    fig, axes = plt.subplots(1, len(axes_run), figsize=(4 * len(axes_run), 3.2), sharey=True, squeeze=False)
    axes = axes[0]
    for ax, axis in zip(axes, axes_run, strict=True):
        pts = [r for r in rows if r['axis'] == axis]
        x = [r['value'] for r in pts]
        m = [r['overall_success_mean'] for r in pts]
        s = [r['overall_success_std'] for r in pts]
        ax.errorbar(x, m, yerr=s, marker='o', capsize=3, label='success')
        ax.set_xlabel(LABELS[axis])
        ax.set_xticks(x)
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3)
        # the episode length on its own axis: a setting can keep success and still slow the agent down
        steps = ax.twinx()
        steps.plot(x, [r['mean_length'] for r in pts], marker='s', ls='--', color='0.5', label='mean episode')
        steps.set_ylim(0, None)
        steps.set_ylabel('mean episode (steps)', color='0.4')
    axes[0].set_ylabel('success (%)')
    save_png(fig, path)


def binomial_se(row, episodes):
    """Standard error (%) of a success rate measured on `episodes` episodes."""
    p = row['overall_success_mean'] / 100.0
    return 100.0 * float(np.sqrt(p * (1.0 - p) / episodes))


def plot_overlay(path, sweeps, labels):
    """Sweep files `sweeps` (read JSON) on shared panels, one per axis they share, one line each."""
    import matplotlib.pyplot as plt

    from mcplanner.evaluation.plots import save_png

    axes_run = [a for a in AXES if all(any(r['axis'] == a for r in f['rows']) for f in sweeps)]
    if not axes_run:
        raise UserError('--plot: the files share no axis; pass sweeps of the same axes')
    fig, axes = plt.subplots(1, len(axes_run), figsize=(4.5 * len(axes_run), 3.4), sharey=True, squeeze=False)
    for ax, axis in zip(axes[0], axes_run, strict=True):
        for f, label in zip(sweeps, labels, strict=True):
            pts = [r for r in f['rows'] if r['axis'] == axis]
            n = 5 * f['episodes_per_task'] * len(f['checkpoints'])
            x = [r['value'] for r in pts]
            se = [binomial_se(r, n) for r in pts]
            ax.errorbar(x, [r['overall_success_mean'] for r in pts], yerr=se, marker='o', capsize=3, label=label)
        ax.set_xlabel(LABELS[axis])
        ax.set_xticks(x)
        ax.set_ylim(-3, 103)
        ax.grid(alpha=0.3)
    first = sweeps[0]
    axes[0][0].set_ylabel('success (%)')
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f'{first["dataset"]}, eval seed {first["eval_seed"]}: success +- binomial s.e.', fontsize=9)
    save_png(fig, path)


def planner_json(pc):
    """A planner config as its JSON row stores it: tuples as lists, enums as strings."""
    return json.loads(json.dumps(dataclasses.asdict(pc), default=str))


def row_key(planner):
    """The key of a row's stored planner (`planner_json`), the same for a config and for its row read back."""
    return json.dumps(planner, sort_keys=True)


def planner_key(pc):
    return row_key(planner_json(pc))


def evaluate_setting(runs, config, episodes, eval_seed):
    """One setting on every run, same episodes -> its row (without axis and value)."""
    t0 = time.time()
    overall, per_task, lengths = [], [], []
    for trained in runs:
        result, _, _ = evaluate(trained, (1, 2, 3, 4, 5), episodes, eval_seed, config, False)
        overall.append(result['overall_success'])
        per_task.append(result['per_task_success'])
        lengths.append(result['mean_length'])
    return {
        'planner': planner_json(config.planner),
        'overall_success_mean': float(np.mean(overall)),
        'overall_success_std': float(np.std(overall)),
        'per_seed': overall,
        'per_task_success': {k: float(np.mean([t[k] for t in per_task])) for k in per_task[0]},
        'mean_length': float(np.mean(lengths)),
        'eval_minutes': round((time.time() - t0) / 60, 2),
    }


def earlier_sweep(path, header):
    """({planner key: row}, wall minutes) of a sweep already written to `path` with the same runs, episodes and
    seed (a killed sweep's settings), or ({}, 0.0) without one; a file of another sweep is refused rather than
    overwritten."""
    previous = read_json(path) if path else None
    if previous is None:
        return {}, 0.0
    differs = [k for k in header if previous.get(k) != header[k]]
    if differs:
        raise UserError(f'{path} holds another sweep (its {", ".join(differs)} differ): pass another --out')
    return {row_key(r['planner']): r for r in previous['rows']}, previous.get('wall_minutes', 0.0)


def sweep_json(header, rows, minutes_before, t0, complete):
    """The sweep so far; `complete` False while settings remain (the same command evaluates those). Its wall
    minutes count every call that wrote the file: `minutes_before` (the earlier calls') plus this one's since t0."""
    minutes = round(minutes_before + (time.time() - t0) / 60, 2)
    return {**header, 'rows': rows, 'complete': complete, **hardware.provenance(), 'wall_minutes': minutes}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--checkpoint', nargs='+', default=None, metavar='RUN')
    p.add_argument('--episodes', type=int, default=10, help='episodes per task (default 10)')
    p.add_argument('--eval-seed', type=int, default=0)
    p.add_argument(
        '--planning',
        choices=['run', *configs.NAMED],
        default='run',
        help="the run's planner, or a named config's with its presets for the run's dataset (paper: Alg. 2 alone)",
    )
    p.add_argument('--set', dest='overrides', action='append', default=[], metavar='SECTION.KEY=VALUE')
    p.add_argument('--axes', nargs='+', default=list(DEFAULT_AXES), choices=list(AXES))
    p.add_argument('--out', default=None, help='JSON path; the PNG goes beside it (with --plot: the PNG)')
    p.add_argument('--plot', nargs='+', default=None, metavar='JSON', help='draw these sweeps together into --out')
    p.add_argument('--labels', nargs='+', default=None, help="with --plot: one per file (default: the files' names)")
    args = p.parse_args()
    if args.plot:
        return overlay(args)
    if not args.checkpoint:
        raise UserError('--checkpoint RUN [RUN ...] is required (or --plot A.json B.json --out F.png)')
    t0 = time.time()
    runs = [load_trained(d) for d in args.checkpoint]
    named = None if args.planning == 'run' else args.planning
    base = configs.planning_of(runs[0].config, configs.parse_overrides(args.overrides), named, runs[0].dataset)
    header = {
        'dataset': runs[0].dataset,
        'checkpoints': args.checkpoint,
        'episodes_per_task': args.episodes,
        'eval_seed': args.eval_seed,
        'planning': args.planning,
    }
    plan = sweep_plan(base, args.axes)
    earlier, minutes_before = earlier_sweep(args.out, header)
    done = dict(earlier)
    for axis, value, config, key in plan:
        if key not in done:  # the base setting appears on every axis: evaluated once
            done[key] = evaluate_setting(runs, config, args.episodes, args.eval_seed)
            print(f'{axis}={value}: {done[key]["overall_success_mean"]:.1f}%', flush=True)
            if args.out:
                so_far = sweep_rows(plan, done, earlier)
                write_json(args.out, sweep_json(header, so_far, minutes_before, t0, complete=False))
    rows = sweep_rows(plan, done, earlier)
    if args.out:
        write_json(args.out, sweep_json(header, rows, minutes_before, t0, complete=True))
        plot(args.out.rsplit('.', 1)[0] + '.png', rows, args.axes)


def overlay(args):
    """--plot: the sweep files drawn together into --out."""
    if not args.out or not args.out.endswith('.png'):
        raise UserError('--plot needs --out F.png')
    labels = args.labels or [path.rsplit('/', 1)[-1].removesuffix('.json') for path in args.plot]
    if len(labels) != len(args.plot):
        raise UserError(f'--labels: {len(labels)} labels for {len(args.plot)} files; pass one per file')
    sweeps = []
    for path in args.plot:
        sweep = read_json(path)
        if sweep is None:
            raise UserError(f'--plot {path}: no such file; pass JSON files that planner_sweep.py wrote')
        sweeps.append(sweep)
    if len({s['dataset'] for s in sweeps}) > 1:
        raise UserError('--plot: the files are sweeps of different datasets; draw each dataset on its own')
    plot_overlay(args.out, sweeps, labels)


def sweep_plan(base, axes):
    """[(axis, value, config, key)] of every setting of `axes` around `base`, in order."""
    plan = []
    for axis in axes:
        for value in AXES[axis]:
            config = setting(base, axis, value)
            plan.append((axis, value, config, planner_key(config.planner)))
    return plan


def sweep_rows(plan, done, earlier):
    """The rows of `plan` ((axis, value, config, key) in order) evaluated so far, then the earlier file's rows of
    settings outside this plan, so that a sweep rerun on other axes keeps what the file held."""
    keys = {key for *_, key in plan}
    placed = [{**done[key], 'axis': axis, 'value': value} for axis, value, _, key in plan if key in done]
    return placed + [row for key, row in earlier.items() if key not in keys]


if __name__ == '__main__':
    main()
