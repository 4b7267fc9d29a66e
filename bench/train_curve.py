"""The pure model's training-length curve: Alg. 2 alone's success and its plans' validity against updates.

    python bench/train_curve.py --point PLANNERS.json VALIDITY.json [TRAINING] [--point ...]
        --out docs/results/train_curve.json [--plot docs/img/train_curve.png]

Each point joins one run's bench/planners.py JSON (its `as_published` row: the success of the seed the validity JSON
names) with that run's bench/plan_validity.py JSON (G(x1, 1, 0)'s keyframes in walls and action norm per stride),
so every number in the curve is read from the JSONs that measured it. The updates are the validity JSON's `step`,
and the planners JSON must list the same checkpoint. TRAINING names how the run was trained (default `cpu`, the
config as committed; e.g. `cpu + train.lambda_ode=1.0`): the plot draws one line per training and seed.
`--plot` draws success and walls against updates.
"""

import argparse
import json
import os

from mcplanner.errors import UserError
from mcplanner.evaluation import reference
from mcplanner.storage import write_json

MAP = 'G(x1,1,0)'
DEFAULT_TRAINING = 'cpu'


def training_order(training):
    """Sort key: the committed config's points first, then each override by name."""
    return (training != DEFAULT_TRAINING, training)


def curve_point(planners, validity, training=DEFAULT_TRAINING):
    """One run's point: {steps, seed, run, training, overall_success, mean_length, keyframes_in_walls,
    action_norm}."""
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
        'training': training,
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
    lines = sorted({(p['training'], p['seed']) for p in points}, key=lambda k: (training_order(k[0]), k[1]))
    for training, seed in lines:
        mine = sorted((p for p in points if (p['training'], p['seed']) == (training, seed)), key=lambda p: p['steps'])
        steps = [p['steps'] / 1000 for p in mine]
        style = 'o-' if training == DEFAULT_TRAINING else 's--'
        label = f'{training}, seed {seed}'
        a.plot(steps, [p['overall_success'] for p in mine], style, label=label)
        b.plot(steps, [100 * p['keyframes_in_walls']['16'] for p in mine], style, label=label)
    if paper is not None:
        a.axhline(paper, color='grey', ls='--', lw=1, label=f'paper ({paper:g})')
    a.set(xlabel='updates (k)', ylabel='success (%)', ylim=(0, 100), title='Alg. 2 alone')
    b.set(xlabel='updates (k)', ylabel='keyframes in walls (%)', title='G(x1, 1, 0), stride 16')
    a.legend(fontsize=7)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        '--point',
        nargs='+',
        action='append',
        required=True,
        metavar='PLANNERS VALIDITY [TRAINING]',
        help="a run's planners JSON, its plan-validity JSON and (optional) how it was trained",
    )
    p.add_argument('--out', required=True, help='JSON path')
    p.add_argument('--plot', default=None, help='PNG path')
    args = p.parse_args()
    points, datasets, eval_seeds = [], set(), set()
    for point in args.point:
        if len(point) not in (2, 3):
            p.error(f'--point takes PLANNERS VALIDITY [TRAINING], got {len(point)} values: {point}')
        planners_path, validity_path, *training = point
        with open(planners_path) as f, open(validity_path) as g:
            planners, validity = json.load(f), json.load(g)
        points.append(curve_point(planners, validity, *training))
        datasets.add(planners['dataset'])
        eval_seeds.add(planners['eval_seed'])
    if len(datasets) > 1 or len(eval_seeds) > 1:
        got = f'{sorted(datasets)} at {sorted(eval_seeds)}'
        raise UserError(f'a curve joins one dataset at one evaluation seed, got {got}')
    points.sort(key=lambda q: (training_order(q['training']), q['seed'], q['steps']))
    for q in points:
        walls = ' / '.join(f'{100 * v:.1f}' for v in q['keyframes_in_walls'].values())
        head = f'{q["run"]:>14} ({q["training"]}) seed {q["seed"]} {q["steps"]:>6} updates'
        print(f'{head}: {q["overall_success"]:5.1f}%  walls {walls}')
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
