"""Three planners on the same runs and the same evaluation episodes (OGBench protocol), to measure the model's
share of the routed planner's success on a PointMaze dataset:

    as_published  Alg. 2 alone: the `paper` config's planner, no routing (the run's model and critic)
    routed        the run's own planner and routing (the `cpu` config's: MCPlanner + the routing layer)
    model_out     the routed planner's decisions, but each step executes the unit vector toward the dense
                  level's target instead of the model's action (planners/closed_loop.py, controller 'line')
    as_published_inverse, routed_inverse
                  the same decisions as as_published / routed, each step executing the run's inverse-dynamics
                  model toward the dense plan's next state (planner.execute 'inverse'; the run needs RUN/inverse:
                  `mcplanner train NAME --workdir RUN --inverse-only`): the model's states without its actions

    python bench/planners.py --checkpoint RUN [RUN ...] --eval-seed 1 [--episodes 50]
        --out docs/results/planners_pointmaze-medium-navigate-v0.json

Writes per planner: per-task success, overall mean +- std over the runs (training seeds), mean episode length.
"""

import sys
import time

import numpy as np

from mcplanner import configs, hardware
from mcplanner.evaluation.protocol import evaluate
from mcplanner.storage import write_json
from mcplanner.training.components import load_trained

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import run_parser, seed_summary  # noqa: E402

TASKS = (1, 2, 3, 4, 5)
INVERSE = {'planner.execute': 'inverse'}
PLANNERS = {  # name -> (named config whose planning it uses, or None for the run's own; controller; overrides)
    'as_published': ('paper', 'model', None),
    'routed': (None, 'model', None),
    'model_out': (None, 'line', None),
    'as_published_inverse': ('paper', 'model', INVERSE),
    'routed_inverse': (None, 'model', INVERSE),
}
DEFAULT_PLANNERS = ('as_published', 'routed', 'model_out')


def one_planner(runs, named, controller, overrides, episodes, seed):
    per_run = []
    for trained in runs:
        config = configs.planning_of(trained.config, overrides, named)
        result, _, _ = evaluate(trained, TASKS, episodes, seed, config, False, controller)
        per_run.append(result)
        print(f'  seed {trained.config.train.seed}: {result["overall_success"]:.1f}%', flush=True)
    return {
        **seed_summary(per_run),
        'coarse_used_fraction': float(np.mean([r['coarse_used_fraction'] for r in per_run])),
        'named_config': named,
        'controller': controller,
        'overrides': overrides or {},
    }


def main():
    p = run_parser(__doc__, many=True)
    p.add_argument('--eval-seed', type=int, default=1, help='default 1: a seed no setting was tuned on')
    p.add_argument('--episodes', type=int, default=50, help='per task (OGBench: 50)')
    p.add_argument('--planners', nargs='+', default=list(DEFAULT_PLANNERS), choices=list(PLANNERS))
    args = p.parse_args()
    t0 = time.time()
    runs = [load_trained(d) for d in args.checkpoint]
    if not runs[0].dataset.startswith('pointmaze'):
        raise SystemExit('bench/planners.py compares on PointMaze, where an action is a velocity')
    rows = {}
    for name in args.planners:
        print(name, flush=True)
        rows[name] = one_planner(runs, *PLANNERS[name], args.episodes, args.eval_seed)
        print(f'{name}: {rows[name]["overall_success_mean"]:.1f} +- {rows[name]["overall_success_std"]:.1f}%')
    out = {
        'dataset': runs[0].dataset,
        'eval_seed': args.eval_seed,
        'episodes_per_task': args.episodes,
        'seeds': [r.config.train.seed for r in runs],
        'checkpoints': args.checkpoint,
        'checkpoint_steps': [r.step for r in runs],
        'planners': rows,
        'wall_minutes': round((time.time() - t0) / 60, 2),
        **hardware.provenance(),
    }
    if args.out:
        write_json(args.out, out)


if __name__ == '__main__':
    main()
