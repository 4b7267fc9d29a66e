"""`mcplanner eval DATASET --checkpoint DIR [DIR ...]`: the OGBench protocol on trained runs."""

import os

from mcplanner import configs, run_folder
from mcplanner.cli.common import (
    add_device_args,
    add_planner_overrides,
    command_line,
    planning_from_args,
    print_eval_summary,
)
from mcplanner.errors import UserError
from mcplanner.evaluation.report import evaluate_runs


def add_parser(sub):
    p = sub.add_parser(
        'eval',
        help='evaluate trained runs under the OGBench protocol',
        description='Tasks 1-5, 50 episodes each by default, success as the env reports it. Several '
        '--checkpoint dirs (training seeds) give mean +- std. Each run plans with the planner and routing it '
        'trained with (RUN/config.json), plus --set. Writes results.json, table.md, plots/. A killed '
        'evaluation resumes with the episodes it finished when the same command is run again.',
    )
    p.add_argument('dataset')
    p.add_argument('--checkpoint', nargs='+', required=True, metavar='DIR', help='run folder(s) from `mcplanner train`')
    p.add_argument('--episodes', type=int, default=None, help="episodes per task (default: the config's, 50)")
    p.add_argument('--tasks', type=int, nargs='+', default=None, help='task ids (default: 1 2 3 4 5)')
    p.add_argument('--eval-seed', type=int, default=0)
    p.add_argument('--out', default=None, help='output folder (default: FIRST_CHECKPOINT/eval)')
    add_planner_overrides(p)
    p.add_argument(
        '--planning',
        default=None,
        choices=configs.NAMED,
        help="plan with this named config's planner and routing instead of the run's own "
        '(paper: Alg. 2 as published, no routing); --set applies on top',
    )
    add_device_args(p)
    p.add_argument('--no-progress', action='store_true')
    p.set_defaults(func=run)


def run(args):
    from mcplanner import sharding
    from mcplanner.training.components import load_trained

    for d in args.checkpoint:
        if not os.path.isdir(d):
            raise UserError(f'--checkpoint {d} is not a folder; pass the --workdir of `mcplanner train`')
    first = load_trained(args.checkpoint[0])
    if first.dataset != args.dataset:
        raise UserError(f'{args.checkpoint[0]} was trained on {first.dataset}, not {args.dataset}')
    _, overrides = planning_from_args(args, first.config)  # refuses training keys before any work
    ec = first.config.eval
    tasks = tuple(args.tasks or ec.tasks)
    bad = [t for t in tasks if not 1 <= t <= 5]
    if bad:
        raise UserError(f'--tasks {bad}: OGBench tasks are 1 to 5')
    episodes = args.episodes or ec.episodes_per_task
    out = args.out or run_folder.path(args.checkpoint[0], run_folder.EVAL)
    s = evaluate_runs(
        args.checkpoint,
        out,
        tasks,
        episodes,
        args.eval_seed,
        overrides,
        command_line(),
        show_progress=not args.no_progress,
        planning=args.planning,
        mesh=sharding.make_mesh(args.devices),
    )
    print_eval_summary(out, s)
    return 0
