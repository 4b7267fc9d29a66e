"""The Markdown results table, laid out like the paper's Table 1, with published figures beside ours."""

from mcplanner.configs import ROUTING_KEYS
from mcplanner.evaluation.reference import PUBLISHED


def routing_features(planner):
    """The routing features a results row planned with (its `planner` settings), named: e.g. '1024 waypoints,
    graph 8, sight, teleporters, step unit', or 'none' (Alg. 2 alone). Results that keep the routing keys in the
    planner section (configs.ROUTING_KEYS) are read too."""
    routing = dict((planner or {}).get('routing') or {})
    for old, new in ROUTING_KEYS.items():
        field = old.partition('.')[2]
        if field in (planner or {}):
            routing.setdefault(new.partition('.')[2], planner[field])
    if not routing.get('waypoints'):
        return 'teleporters' if routing.get('avoid_jumps') else 'none'
    named = [f'{routing["waypoints"]} waypoints']
    if routing.get('edge'):
        named.append(f'graph {routing["edge"]}')
    for key, name in FEATURES:
        if routing.get(key):  # the feature, with those of its settings that are not off
            settings = FEATURE_SETTINGS.get(key, ())
            named.append(name + ''.join(f' {label} {routing[k]:g}' for k, label in settings if routing.get(k)))
    return ', '.join(named)


FEATURES = (('line_of_sight', 'sight'), ('avoid_jumps', 'teleporters'), ('calibrate_steps', 'step unit'))
FEATURE_SETTINGS = {'line_of_sight': (('sight_margin', 'margin'), ('goal_slack', 'goal slack'))}


def results_table(rows):
    """rows: dicts with dataset, overall_success_mean, overall_success_std, seeds, episodes_per_task, the
    `method` they measure (one for all rows; older results are MCPlanner's) and the `planner` settings, whose
    routing features the table names."""
    method = rows[0].get('method', 'mcplanner') if rows else 'mcplanner'
    ours = 'MCPlanner (ours)' if method == 'mcplanner' else f'{method} (measured here)'
    lines = [
        f'| Environment | Dataset | {ours} | seeds x tasks x episodes | routing | MCPlanner (paper) | best published |',
        '|---|---|---|---|---|---|---|',
    ]
    for r in rows:
        env, _, rest = r['dataset'].partition('-')
        paper, best, who = PUBLISHED.get(r['dataset'], (None, None, ''))
        ours = f'{r["overall_success_mean"]:.0f} ±{r["overall_success_std"]:.0f}'
        lines.append(
            f'| {env} | {rest} | {ours} | {len(r["seeds"])} x {len(r["per_task_success"])} x {r["episodes_per_task"]} '
            f'| {routing_features(r.get("planner"))} '
            f'| {paper if paper is not None else "-"} | {best if best is not None else "-"} ({who}) |'
        )
    return '\n'.join(lines) + '\n'


def methods_table(rows):
    """One row per dataset, one column per method (rows: results with a `method`), each cell mean ±std over
    training seeds, with the routing layer as the run planned (the results' `planner.routing`)."""
    methods = sorted({r['method'] for r in rows}, key=lambda m: (m != 'mcplanner', m))
    cells = {(r['dataset'], r['method']): r for r in rows}
    lines = ['| Dataset | ' + ' | '.join(methods) + ' |', '|---|' + '---|' * len(methods)]
    for dataset in sorted({r['dataset'] for r in rows}):
        row = []
        for m in methods:
            r = cells.get((dataset, m))
            row.append('-' if r is None else f'{r["overall_success_mean"]:.0f} ±{r["overall_success_std"]:.0f}')
        lines.append(f'| {dataset} | ' + ' | '.join(row) + ' |')
    return '\n'.join(lines) + '\n'


# bench/planners.py's rows, in the order the table shows them, with their column headings.
PLANNER_COLUMNS = {
    'as_published': 'as published (Alg. 2 alone)',
    'routed': 'MCPlanner + routing',
    'routed_inverse': 'routed, states tracked (inverse model)',
    'routed_inverse_ahead8': 'routed, states tracked 8 steps ahead',
    'routed_smoothed16': "routed, the model's actions averaged over 16 steps x 3",
    'as_published_inverse': 'Alg. 2, states tracked (inverse model)',
    'model_out': 'routing, model out (line)',
}


def planners_table(files):
    """files: bench/planners.py JSONs (several may hold different planners of one dataset, measured on the same
    runs and episodes). One row per dataset, one column per planner: success ±std over training seeds and the
    mean episode in steps; last, each routed row's mean episode as a multiple of the model-out row's."""
    cells, rows = {}, {}
    for f in files:
        key = (f['eval_seed'], f['episodes_per_task'], tuple(f['seeds']), tuple(f['checkpoints']))
        if rows.setdefault(f['dataset'], key) != key:
            raise ValueError(
                f'{f["dataset"]}: planner files measured on different episodes or seeds ({rows[f["dataset"]]} and'
                f' {key} as (eval seed, episodes per task, training seeds, runs)); give one set per dataset'
            )
        for name, p in f['planners'].items():
            cells[(f['dataset'], name)] = p
    shown = [p for p in PLANNER_COLUMNS if any(name == p for _, name in cells)]
    head = ['dataset', 'eval seed', 'seeds x episodes per task', *(PLANNER_COLUMNS[p] for p in shown)]
    lines = ['| ' + ' | '.join(head) + ' | length / model out |', '|---' * (len(head) + 1) + '|']
    for dataset, (seed, episodes, seeds, _) in sorted(rows.items()):
        row = [dataset.removesuffix('-v0'), str(seed), f'{len(seeds)} x {episodes}']
        row += [_planner_cell(cells.get((dataset, p)), len(seeds)) for p in shown]
        row.append(_length_ratios(cells, dataset))
        lines.append('| ' + ' | '.join(row) + ' |')
    return '\n'.join(lines) + '\n\nCells: success % ±std over training seeds (mean episode in steps).\n'


def _planner_cell(c, row_seeds):
    if c is None:
        return '-'
    cell = f'{c["overall_success_mean"]:.1f} ±{c["overall_success_std"]:.1f} ({c["mean_length"]:.0f})'
    n = len(c.get('seeds', ())) or row_seeds  # a merged file's planner may have run on fewer seeds than its row
    return cell if n == row_seeds else f'{cell} [seeds {", ".join(map(str, c["seeds"]))}]'


def _length_ratios(cells, dataset):
    line = cells.get((dataset, 'model_out'))
    routed = [(p, cells.get((dataset, p))) for p in PLANNER_COLUMNS if p.startswith('routed')]
    # Only over the same training seeds as the line's (a merged file's planners may have run on different ones).
    routed = [(p, c) for p, c in routed if c is not None and c.get('seeds') == line.get('seeds')] if line else []
    if not routed:
        return '-'
    return ', '.join(f'{p} {c["mean_length"] / line["mean_length"]:.2f}x' for p, c in routed)
