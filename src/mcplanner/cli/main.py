"""`mcplanner`: the command-line entry point."""

import argparse
import sys

from mcplanner import __version__, compile_cache
from mcplanner.errors import UserError


def build_parser():
    from mcplanner.cli import data_cmd

    parser = argparse.ArgumentParser(
        prog='mcplanner',
        description='MCPlanner: one GCTM that plans coarse subgoals and dense motion, trained and evaluated on '
        'OGBench datasets.',
    )
    parser.add_argument('--version', action='version', version=f'mcplanner {__version__}')
    sub = parser.add_subparsers(dest='command', required=True)
    data_cmd.add_parser(sub)
    for module in _optional_modules():
        module.add_parser(sub)
    return parser


def _optional_modules():
    from mcplanner.cli import bench_cmd, eval_cmd, expert_cmd, plan_cmd, report_cmd, run_cmd, train_cmd

    return [run_cmd, train_cmd, eval_cmd, plan_cmd, report_cmd, bench_cmd, expert_cmd]


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    compile_cache.enable()
    try:
        return int(args.func(args) or 0)
    except UserError as e:
        print(f'mcplanner {args.command}: error: {e}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
