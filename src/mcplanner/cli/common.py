"""Arguments and helpers shared by subcommands."""

import os
import shlex
import sys

from mcplanner import configs


def add_config_args(p, default='cpu'):
    p.add_argument('--config', default=default, choices=configs.NAMED, help=f'named config (default: {default})')
    p.add_argument(
        '--set',
        dest='overrides',
        action='append',
        default=[],
        metavar='SECTION.KEY=VALUE',
        help='override a config value, e.g. --set train.steps=2000 (repeatable)',
    )


def add_planner_overrides(p):
    p.add_argument(
        '--set',
        dest='overrides',
        action='append',
        default=[],
        metavar='planner.KEY=VALUE',
        help='override planner settings, e.g. --set planner.waypoints=2048 (the base is the current planner '
        "of the run's named config, e.g. configs/cpu.json)",
    )


def planner_from_args(args, run_config):
    """The planner a trained run plans with, plus --set (add_planner_overrides); training keys are refused."""
    return configs.planner_of(run_config, configs.parse_overrides(args.overrides))


def config_from_args(args):
    return configs.load(args.config, configs.parse_overrides(args.overrides))


def command_line():
    return 'mcplanner ' + ' '.join(shlex.quote(a) for a in sys.argv[1:])


def default_workdir(dataset, config_name, seed):
    return f'runs/{dataset}/{config_name}-seed{seed}'


def print_eval_summary(out, summary):
    """The Table-1-style row, per-task success and where the files are, after an evaluation."""
    with open(os.path.join(out, 'table.md')) as f:
        print(f.read())
    for k, v in summary['per_task_success'].items():
        print(f'  {k}: {v:.1f}%')
    print(f'results: {out}/results.json  plots: {out}/plots/')
