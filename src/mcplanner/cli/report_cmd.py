"""`mcplanner report`: gather eval results into docs/results/eval_<dataset>.json and a Markdown table."""

import glob
import os

from mcplanner.errors import UserError
from mcplanner.evaluation.tables import methods_table, planners_table, results_table
from mcplanner.storage import read_json, write_json, write_text

KEYS = (
    'dataset',
    'overall_success_mean',
    'overall_success_std',
    'per_task_success',
    'per_task_success_std',
    'seeds',
    'episodes_per_task',
    'config',
    'planner',
    'command',
    'train_minutes',
    'eval_minutes',
    'paper_mcplanner',
    'best_published',
    'hardware',
    'eval_seed',
    'method',
)


def add_parser(sub):
    p = sub.add_parser(
        'report',
        help='collect eval results into a table (and docs/results JSON)',
        description='Find results.json files under --runs, print the Table-1-style summary, and with '
        '--results-dir write eval_<dataset>.json (one per dataset: the newest) plus table.md there. '
        'With --merge A/results.json B/results.json --out DIR, join evaluations of different training seeds '
        '(separate `mcplanner eval` calls under the same protocol and planner) into one multi-seed results.json. '
        'With --planners FILE..., the table of bench/planners.py JSONs (as published, routed, model out).',
    )
    p.add_argument('--runs', default='runs', help='folder to search for */results.json')
    p.add_argument('--results-dir', default=None, help='e.g. docs/results')
    p.add_argument('--merge', nargs='+', default=None, metavar='RESULTS_JSON', help='results.json files to merge')
    p.add_argument('--out', default=None, help='with --merge: folder for the merged results.json, table.md, plots/')
    p.add_argument(
        '--planners', nargs='+', default=None, metavar='PLANNERS_JSON', help='bench/planners.py JSONs to tabulate'
    )
    p.set_defaults(func=run)


def collect(runs_dir):
    latest = {}
    for path in glob.glob(os.path.join(runs_dir, '**', 'results.json'), recursive=True):
        try:
            mtime = os.path.getmtime(path)
        except FileNotFoundError:  # removed since the glob (a run folder being cleaned up)
            continue
        r = read_json(path)  # a corrupt file is a UserError naming it; None if it went since
        if not isinstance(r, dict) or 'overall_success_mean' not in r:
            continue
        r['_mtime'], r['method'] = mtime, r.get('method', 'mcplanner')  # older results are MCPlanner's
        key = (r['dataset'], r['method'])
        if key not in latest or r['_mtime'] > latest[key]['_mtime']:
            latest[key] = r
    return [latest[k] for k in sorted(latest)]


def result_file(row):
    """eval_<dataset>.json for MCPlanner, eval_<dataset>_<method>.json for a baseline."""
    method = '' if row['method'] == 'mcplanner' else f'_{row["method"]}'
    return f'eval_{row["dataset"]}{method}.json'


def run(args):
    if args.merge:
        return merge(args)
    if args.planners:
        return planners(args)
    rows = collect(args.runs)
    if not rows:
        print(f'no results.json under {args.runs}; run `mcplanner eval` first')
        return 1
    ours = [r for r in rows if r['method'] == 'mcplanner']
    table = results_table(ours) if ours else ''
    if len({r['method'] for r in rows}) > 1:
        table += '\n' + methods_table(rows)
    print(table)
    if args.results_dir:
        for r in rows:
            kept = {k: r.get(k) for k in KEYS} | ({'merged_from': r['merged_from']} if 'merged_from' in r else {})
            write_json(os.path.join(args.results_dir, result_file(r)), kept)
        write_text(os.path.join(args.results_dir, 'table.md'), table)
        print(f'wrote {len(rows)} eval_<dataset>[_<method>].json and table.md to {args.results_dir}')
    return 0


def merge(args):
    from mcplanner.cli.common import command_line
    from mcplanner.evaluation.merge import merge_results

    if not args.out:
        raise UserError('--merge needs --out DIR, the folder for the merged results.json')
    s = merge_results(args.merge, args.out, command_line())
    print(results_table([s]))
    print(f'merged seeds {s["seeds"]} -> {args.out}/results.json')
    return 0


def planners(args):
    """The planner table of bench/planners.py JSONs; with --results-dir also planners_table.md there."""
    files = [read_json(f) for f in args.planners]
    missing = [f for f, r in zip(args.planners, files, strict=True) if r is None]
    if missing:
        raise UserError(f'--planners: no such file {missing[0]}; write it with bench/planners.py --out')
    try:
        table = planners_table(files)
    except ValueError as e:
        raise UserError(f'--planners: {e}') from e
    except (KeyError, TypeError) as e:
        raise UserError(f'--planners: a file lacks {e}; give the JSONs that bench/planners.py --out writes') from e
    print(table)
    if args.results_dir:
        write_text(os.path.join(args.results_dir, 'planners_table.md'), table)
    return 0
