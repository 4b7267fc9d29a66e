"""The paper's ablation tables (Sec. 5.3, App. D) for one dataset, in the paper's layout, from measured files.

    python bench/ablations.py --row mcplanner=PLANNERS.json --row mcplanner2=TWO.json --row no_ms=NOMS.json
                              --row no_ot=NOOT.json --row no_ctrl=NOCTRL.json --sweep SWEEP.json
                              --out docs/results/ablations_pointmaze-medium-navigate-v0.json

Every number is read, none is run here. A --row LABEL=FILE[:PLANNER] is a bench/planners.py file of that variant's
runs (default row: `as_published`, Alg. 2 alone, as the paper ablates; `mcplanner2` for the two-model variant):
mcplanner the committed training, mcplanner2 the two-model planner, no_ms / no_ot / no_ctrl runs trained with
`--set train.use_ms=false` / `train.ot=false` / `train.use_ctrl=false`. A --sweep is a bench/planner_sweep.py file
(`--planning paper`) whose N, K and r axes fill Table 3, Figure 3 and Table 6. All files must share the dataset,
the evaluation seed and the episodes per task. Cells without a file are printed as "-" and left out of the JSON.
"""

import argparse

from mcplanner import hardware
from mcplanner.evaluation.reference import ABLATIONS
from mcplanner.storage import read_json, write_json

# table -> (what varies, its columns in the paper's order); a column is a --row label or a sweep axis value
TABLES = {
    'table2': ('variant', ('mcplanner', 'mcplanner2', 'no_ms', 'no_ot')),
    'table3': ('coarse_times', (2, 5, 10)),
    'figure3': ('num_candidates', (1, 4, 16, 32)),
    'table5': ('variant', ('mcplanner', 'no_ctrl')),
    'table6': ('refine_steps', (0, 2, 4)),
}
ROWS = tuple(
    dict.fromkeys(c for axis, columns in TABLES.values() if axis == 'variant' for c in columns)
)  # --row labels
DEFAULT_PLANNER = {'mcplanner2': 'mcplanner2'}  # else as_published


def cell(mean, std, seeds, length, source):
    return {
        'overall_success_mean': float(mean),
        'overall_success_std': float(std),
        'seeds': int(seeds),
        'mean_length': float(length),
        'source': source,
    }


def row_cell(path, spec, label):
    """The cell of --row LABEL=FILE[:PLANNER] from a bench/planners.py file."""
    planner = spec or DEFAULT_PLANNER.get(label, 'as_published')
    data = read_json(path)
    if planner not in data.get('planners', {}):
        raise SystemExit(f'--row {label}: {path} has no {planner} row (it has {", ".join(data.get("planners", {}))})')
    r = data['planners'][planner]
    seeds = len(r.get('seeds', data['seeds']))
    return data, cell(r['overall_success_mean'], r['overall_success_std'], seeds, r['mean_length'], f'{path}:{planner}')


def sweep_cells(path):
    """{(axis, value): cell} of a bench/planner_sweep.py file."""
    data = read_json(path)
    if data.get('planning') != 'paper':
        raise SystemExit(f'--sweep {path}: a sweep of the planner as published (--planning paper) is needed')
    out = {}
    for r in data['rows']:
        n = len(r['per_seed'])
        out[(r['axis'], r['value'])] = cell(
            r['overall_success_mean'], r['overall_success_std'], n, r['mean_length'], f'{path}:{r["axis"]}={r["value"]}'
        )
    return data, out


def check_same_episodes(files):
    """SystemExit unless every file has the same (dataset, eval seed, episodes per task)."""
    keys = {path: (f['dataset'], f['eval_seed'], f['episodes_per_task']) for path, f in files.items()}
    if len(set(keys.values())) > 1:
        listed = '; '.join(f'{p}: {k}' for p, k in keys.items())
        raise SystemExit(f'the files differ in (dataset, eval seed, episodes per task): {listed}')
    return next(iter(keys.values()))


def assemble(rows, sweeps):
    """rows {label: (path, planner or None)}, sweeps [path] -> the ablations JSON (without provenance)."""
    files, cells = {}, {}
    for label, (path, planner) in rows.items():
        files[path], cells[('variant', label)] = row_cell(path, planner, label)
    for path in sweeps:
        files[path], found = sweep_cells(path)
        cells.update(found)
    if not files:
        raise SystemExit('pass at least one --row or --sweep')
    dataset, eval_seed, episodes = check_same_episodes(files)
    tables = {}
    for name, (axis, columns) in TABLES.items():
        got = {str(c): cells[(axis, c)] for c in columns if (axis, c) in cells}
        if got:
            tables[name] = got
    return {
        'dataset': dataset,
        'eval_seed': eval_seed,
        'episodes_per_task': episodes,
        'tables': tables,
        'paper': {k: dict(zip(map(str, TABLES[k][1]), v, strict=True)) for k, v in ABLATIONS.get(dataset, {}).items()},
    }


def _entry(c):
    """'mean +- std (training seeds)' of a cell, '-' without one."""
    return '-' if c is None else f'{c["overall_success_mean"]:.1f} +- {c["overall_success_std"]:.1f} ({c["seeds"]})'


def markdown(result):
    """One markdown table per ablation table: ours (mean +- std over training seeds, seeds) and the paper's."""
    lines = []
    for name, (_, columns) in TABLES.items():
        ours = result['tables'].get(name, {})
        paper = result['paper'].get(name, {})
        lines += [f'{name}', '| | ' + ' | '.join(map(str, columns)) + ' |', '|---' * (len(columns) + 1) + '|']
        lines.append('| ours | ' + ' | '.join(_entry(ours.get(str(c))) for c in columns) + ' |')
        if paper:
            lines.append('| paper | ' + ' | '.join(str(paper.get(str(c), '-')) for c in columns) + ' |')
        lines.append('')
    return '\n'.join(lines)


def parse_row(text):
    label, sep, rest = text.partition('=')
    if not sep or label not in ROWS:
        raise SystemExit(f'--row {text!r}: LABEL=FILE[:PLANNER] with LABEL one of {", ".join(ROWS)}')
    path, _, planner = rest.partition(':')
    return label, (path, planner or None)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--row', action='append', default=[], metavar='LABEL=FILE[:PLANNER]')
    p.add_argument('--sweep', nargs='+', default=[], metavar='JSON')
    p.add_argument('--out', default=None, help='the ablations JSON (docs/results/ablations_<dataset>.json)')
    args = p.parse_args()
    rows = dict(parse_row(r) for r in args.row)
    result = assemble(rows, args.sweep)
    print(markdown(result))
    if args.out:
        write_json(args.out, {**result, **hardware.provenance()})


if __name__ == '__main__':
    main()
