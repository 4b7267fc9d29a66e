"""Merge evaluations of different training seeds, run as separate `mcplanner eval` calls (side by side, or
at different times), into the one multi-seed results.json that `mcplanner eval --checkpoint A B` writes.

Only evaluations under the same protocol merge: same dataset, tasks, episodes per task, evaluation seed,
named config and planner settings, and no training seed twice."""

import json

from mcplanner.configs import RoutingConfig
from mcplanner.errors import UserError
from mcplanner.evaluation.report import summarize, write_summary
from mcplanner.storage import read_json

SAME = ('dataset', 'episodes_per_task', 'eval_seed', 'config', 'planner')
# routing keys newer than some results files, at their default (off) value
ROUTING_OFF = {key: getattr(RoutingConfig(), key) for key in ('goal_slack', 'sight_margin')}


def seed_runs(result, path):
    """The per-seed entries of one results.json: its 'runs', or, for a one-seed summary saved without them
    (docs/results/eval_*.json), the summary itself."""
    if result.get('runs'):
        return result['runs']
    if len(result['seeds']) != 1:
        raise UserError(
            f'{path} holds {len(result["seeds"])} seeds but not their per-seed runs; merge the run '
            "folders' results.json instead"
        )
    return [
        {
            'per_task_success': result['per_task_success'],
            'overall_success': result['overall_success_mean'],
            'train_seed': result['seeds'][0],
            'train_minutes': result['train_minutes'][0],
            'eval_minutes': result['eval_minutes'][0],
        }
    ]


def load_result(path):
    result = read_json(path)  # a corrupt file is a UserError naming it
    if result is None:
        raise UserError(f'--merge {path}: no such file; pass the results.json that `mcplanner eval` wrote')
    if 'overall_success_mean' not in result or 'seeds' not in result:
        raise UserError(f'--merge {path} is not an evaluation results.json (no overall_success_mean or seeds)')
    return result


def merge_results(paths, out_dir, command):
    """Reads the results.json files at `paths`, checks that they share the protocol, writes the merged
    results.json, table.md and plots/success.png to `out_dir`, and returns the merged summary."""
    if len(paths) < 2:
        raise UserError('--merge needs at least two results.json files')
    results = [load_result(p) for p in paths]
    for r in results:  # evaluations written before baselines existed are MCPlanner's
        if isinstance(r.get('planner'), dict):
            r['planner'] = {'method': 'mcplanner', **r['planner']}
            if isinstance(r['planner'].get('routing'), dict):  # a routing key a file lacks was off when it ran
                r['planner']['routing'] = {**ROUTING_OFF, **r['planner']['routing']}
    for key in SAME:
        values = [json.dumps(r.get(key), sort_keys=True) for r in results]
        odd = next((i for i, v in enumerate(values) if v != values[0]), None)
        if odd is not None:
            raise UserError(
                f'--merge: {paths[0]} and {paths[odd]} differ in {key}; only evaluations under the same protocol '
                'and planner merge'
            )
    tasks = [sorted(r['per_task_success']) for r in results]
    if any(t != tasks[0] for t in tasks):
        raise UserError(f'--merge: the files evaluate different tasks ({tasks}); evaluate the same tasks')
    runs = [run for r, p in zip(results, paths, strict=True) for run in seed_runs(r, p)]
    seeds = [run['train_seed'] for run in runs]
    if len(set(seeds)) < len(seeds):
        raise UserError(f'--merge: training seed(s) {sorted({s for s in seeds if seeds.count(s) > 1})} appear twice')
    first = results[0]
    summary = summarize(
        runs,
        first['dataset'],
        first['config'],
        first['planner'],
        first['eval_seed'],
        first['episodes_per_task'],
        '; '.join([r['command'] for r in results if r.get('command')] + [command]),
    )
    hardware = list(dict.fromkeys(r['hardware'] for r in results if r.get('hardware')))  # in the files' order
    summary['hardware'] = ' / '.join(hardware) or summary['hardware']  # where the evaluations ran, not here
    summary['merged_from'] = list(paths)
    write_summary(out_dir, summary)
    return summary
