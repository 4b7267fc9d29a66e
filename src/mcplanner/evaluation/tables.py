"""The Markdown results table, laid out like the paper's Table 1, with published figures beside ours."""

from mcplanner.evaluation.reference import PUBLISHED


def results_table(rows):
    """rows: dicts with dataset, overall_success_mean, overall_success_std, seeds, episodes_per_task, and the
    `method` they measure (one for all rows; older results are MCPlanner's)."""
    method = rows[0].get('method', 'mcplanner') if rows else 'mcplanner'
    ours = 'MCPlanner (ours)' if method == 'mcplanner' else f'{method} (measured here)'
    lines = [
        f'| Environment | Dataset | {ours} | seeds x tasks x episodes | MCPlanner (paper) | best published |',
        '|---|---|---|---|---|---|',
    ]
    for r in rows:
        env, _, rest = r['dataset'].partition('-')
        paper, best, who = PUBLISHED.get(r['dataset'], (None, None, ''))
        ours = f'{r["overall_success_mean"]:.0f} ±{r["overall_success_std"]:.0f}'
        lines.append(
            f'| {env} | {rest} | {ours} | {len(r["seeds"])} x {len(r["per_task_success"])} x {r["episodes_per_task"]} '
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
