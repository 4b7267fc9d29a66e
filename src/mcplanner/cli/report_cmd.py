"""`mcplanner report`: gather eval results into docs/results/eval_<dataset>.json and a Markdown table."""

import glob
import json
import os

from mcplanner.evaluation.tables import results_table
from mcplanner.storage import write_json, write_text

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
)


def add_parser(sub):
    p = sub.add_parser(
        'report',
        help='collect eval results into a table (and docs/results JSON)',
        description='Find results.json files under --runs, print the Table-1-style summary, and with '
        '--results-dir write eval_<dataset>.json (one per dataset: the newest) plus table.md there.',
    )
    p.add_argument('--runs', default='runs', help='folder to search for */results.json')
    p.add_argument('--results-dir', default=None, help='e.g. docs/results')
    p.set_defaults(func=run)


def collect(runs_dir):
    latest = {}
    for path in glob.glob(os.path.join(runs_dir, '**', 'results.json'), recursive=True):
        with open(path) as f:
            r = json.load(f)
        if 'overall_success_mean' not in r:
            continue
        r['_mtime'] = os.path.getmtime(path)
        if r['dataset'] not in latest or r['_mtime'] > latest[r['dataset']]['_mtime']:
            latest[r['dataset']] = r
    return [latest[k] for k in sorted(latest)]


def run(args):
    rows = collect(args.runs)
    if not rows:
        print(f'no results.json under {args.runs}; run `mcplanner eval` first')
        return 1
    table = results_table(rows)
    print(table)
    if args.results_dir:
        for r in rows:
            write_json(os.path.join(args.results_dir, f'eval_{r["dataset"]}.json'), {k: r.get(k) for k in KEYS})
        write_text(os.path.join(args.results_dir, 'table.md'), table)
        print(f'wrote {len(rows)} eval_<dataset>.json and table.md to {args.results_dir}')
    return 0
