"""`mcplanner bench NAME [ARGS]`: run a benchmark script from the repository's bench/ folder."""

import os
import runpy
import sys

from mcplanner.errors import UserError

NAMES = ('train', 'plan', 'sampler')


def add_parser(sub):
    p = sub.add_parser(
        'bench',
        help='run a benchmark from bench/ (train, plan, sampler)',
        description='Runs bench/NAME_bench.py of this checkout; extra arguments go to the script '
        '(see `mcplanner bench NAME --help`).',
    )
    p.add_argument('name', choices=NAMES)
    p.add_argument('args', nargs='...', help='arguments for the benchmark script')
    p.set_defaults(func=run)


def run(args):
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(os.getcwd(), 'bench'), os.path.normpath(os.path.join(here, '..', '..', '..', 'bench'))]
    for folder in candidates:
        script = os.path.join(folder, f'{args.name}_bench.py')
        if os.path.exists(script):
            sys.argv = [script, *args.args]
            runpy.run_path(script, run_name='__main__')
            return 0
    raise UserError(
        f'bench/{args.name}_bench.py not found; run from the repository root (benchmarks are not installed)'
    )
