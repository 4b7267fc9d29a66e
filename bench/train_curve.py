"""The pure model's training-length curve: Alg. 2 alone's success and its plans' validity against updates.

    python bench/train_curve.py --point PLANNERS.json VALIDITY.json [--point ...] --out docs/results/train_curve.json

Each point joins one run's bench/planners.py JSON (its `as_published` row: the success of the seed the validity JSON
names) with that run's bench/plan_validity.py JSON (G(x1, 1, 0)'s keyframes in walls and action norm per stride),
so every number in the curve is read from the JSONs that measured it. The updates are the validity JSON's `step`,
and the planners JSON must list the same checkpoint. `--plot` draws success and walls against updates.
"""

import argparse
import json
import os

from mcplanner.errors import UserError
from mcplanner.evaluation import reference
from mcplanner.storage import write_json

MAP = 'G(x1,1,0)'


def curve_point(planners, validity):
    """One run's point: {steps, seed, run, overall_success, mean_length, keyframes_in_walls, action_norm}."""
    run = validity['checkpoint']
    if run not in planners['checkpoints']:
        raise UserError(f'the planners JSON measured {planners["checkpoints"]}, not {run}: pair each run with its own')
    row = planners['planners'].get('as_published')
    if row is None:
        raise UserError('the planners JSON has no as_published row: run bench/planners.py --planners as_published')
    at = planners['checkpoints'].index(run)
    by_stride = validity['by_stride']
    return {
        'steps': int(validity['step']),
        'seed': int(planners['seeds'][at]),
        'run': os.path.basename(run.rstrip('/')),
        'overall_success': row['per_seed'][at],
        'mean_length': row['mean_length'] if len(planners['checkpoints']) == 1 else None,
        'keyframes_in_walls': {k: by_stride[k][MAP]['keyframes_in_walls'] for k in by_stride},
        'action_norm': {k: by_stride[k][MAP]['mean_action_norm'] for k in by_stride},
    }


def plot(path, points, paper=None):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from mcplanner.evaluation.plots import save_png

    fig, (a, b) = plt.subplots(1, 2, figsize=(8, 3.2))
    for seed in sorted({p['seed'] for p in points}):
        mine = sorted((p for p in points if p['seed'] == seed), key=lambda p: p['steps'])
        steps = [p['steps'] / 1000 for p in mine]
        a.plot(steps, [p['overall_success'] for p in mine], 'o-', label=f'training seed {seed}')
        b.plot(steps, [100 * p['keyframes_in_walls']['16'] for p in mine], 'o-', label=f'training seed {seed}')
    if paper is not None:
        a.axhline(paper, color='grey', ls='--', lw=1, label=f'paper ({paper:g})')
    a.set(xlabel='updates (k)', ylabel='success (%)', ylim=(0, 100), title='Alg. 2 alone')
    b.set(xlabel='updates (k)', ylabel='keyframes in walls (%)', title='G(x1, 1, 0), stride 16')
    a.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--point', nargs=2, action='append', required=True, metavar=('PLANNERS', 'VALIDITY'))
    p.add_argument('--out', required=True, help='JSON path')
    p.add_argument('--plot', default=None, help='PNG path')
    args = p.parse_args()
    points, datasets, eval_seeds = [], set(), set()
    for planners_path, validity_path in args.point:
        with open(planners_path) as f, open(validity_path) as g:
            planners, validity = json.load(f), json.load(g)
        points.append(curve_point(planners, validity))
        datasets.add(planners['dataset'])
        eval_seeds.add(planners['eval_seed'])
    if len(datasets) > 1 or len(eval_seeds) > 1:
        got = f'{sorted(datasets)} at {sorted(eval_seeds)}'
        raise UserError(f'a curve joins one dataset at one evaluation seed, got {got}')
    points.sort(key=lambda q: (q['seed'], q['steps']))
    for q in points:
        walls = ' / '.join(f'{100 * v:.1f}' for v in q['keyframes_in_walls'].values())
        print(f'{q["run"]:>14} seed {q["seed"]} {q["steps"]:>6} updates: {q["overall_success"]:5.1f}%  walls {walls}')
    dataset = datasets.pop()
    write_json(
        args.out,
        {
            'dataset': dataset,
            'eval_seed': eval_seeds.pop(),
            'planner': 'as_published',
            'points': points,
            'sources': args.point,
        },
    )
    if args.plot:
        plot(args.plot, points, reference.PUBLISHED.get(dataset, (None,))[0])


if __name__ == '__main__':
    main()
