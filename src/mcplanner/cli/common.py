"""Arguments and helpers shared by subcommands."""

import os
import shlex
import sys

from mcplanner import configs


def _add_set(p, metavar, help):
    p.add_argument('--set', dest='overrides', action='append', default=[], metavar=metavar, help=help)


def add_config_args(p, default='cpu'):
    p.add_argument('--config', default=default, choices=configs.NAMED, help=f'named config (default: {default})')
    _add_set(p, 'SECTION.KEY=VALUE', 'override a config value, e.g. --set train.steps=2000 (repeatable)')


def add_planner_overrides(p):
    _add_set(
        p,
        'SECTION.KEY=VALUE',
        'override planner.* or routing.* settings, e.g. --set routing.waypoints=0 (the base is the planner and '
        'routing the run trained with, in RUN/config.json; repeatable)',
    )


def add_device_args(p, multi_host=False):
    p.add_argument(
        '--devices',
        type=int,
        default=0,
        help='devices that share each batch, data-parallel over a jax.sharding mesh (default 0: all visible)',
    )
    if not multi_host:
        return
    g = p.add_argument_group('several machines (jax.distributed; start the same command on every host)')
    g.add_argument('--coordinator', default=None, metavar='HOST:PORT', help="process 0's address")
    g.add_argument('--num-processes', type=int, default=None)
    g.add_argument('--process-id', type=int, default=None)
    g.add_argument(
        '--distributed', action='store_true', help='jax.distributed.initialize() with what the cluster provides'
    )


def init_devices(args):
    """jax.distributed for --coordinator/--distributed (add_device_args); a no-op on one machine."""
    from mcplanner import sharding

    sharding.initialize(args.coordinator, args.num_processes, args.process_id, auto=args.distributed)


def planning_from_args(args, run_config):
    """(the Config a trained run plans with, the overrides) for --set (add_planner_overrides); training keys
    are refused."""
    overrides = configs.parse_overrides(args.overrides)
    return configs.planning_of(run_config, overrides), overrides


def config_from_args(args, dataset=None):
    """The named config --config with its presets for `dataset`, --method's choices (where the command has it)
    and --set applied."""
    method = getattr(args, 'method', configs.Method.MCPLANNER)
    return configs.load(args.config, configs.parse_overrides(args.overrides), dataset=dataset, method=method)


def command_line():
    return 'mcplanner ' + ' '.join(shlex.quote(a) for a in sys.argv[1:])


def default_workdir(dataset, config_name, seed, method=configs.Method.MCPLANNER):
    """runs/DATASET/CONFIG-seedSEED, with a baseline's name in front (diffuser-cpu-seed0)."""
    prefix = '' if method == configs.Method.MCPLANNER else f'{method}-'
    return f'runs/{dataset}/{prefix}{config_name}-seed{seed}'


def print_eval_summary(out, summary):
    """The Table-1-style row, per-task success and where the files are, after an evaluation."""
    with open(os.path.join(out, 'table.md')) as f:
        print(f.read())
    for k, v in summary['per_task_success'].items():
        print(f'  {k}: {v:.1f}%')
    print(f'results: {out}/results.json  plots: {out}/plots/')
