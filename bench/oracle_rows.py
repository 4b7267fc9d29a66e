"""The data's own motion beside the planners: OGBench's PointMaze oracle on the protocol's episodes, with the
datasets' action noise (0.5: how the data moves) and without it (the rule alone), next to the planners of
bench/planners.py on the same evaluation seed.

    python bench/oracle_rows.py [--datasets NAME ...] --eval-seed 1 [--episodes 50]
        [--planners-dir docs/results] --out docs/results/oracle_rows.json [--plot docs/img/oracle_rows.png]

No run is needed: the oracle reads the env's own goal. Per dataset and oracle: per-task success, overall success,
mean episode (steps; a failed episode counts the time limit); and, where docs/results/planners_<dataset>.json
exists (same evaluation seed and episodes), each of its planners' mean episode over the noisy oracle's; at the end,
the table of docs/RESULTS.md. Each dataset is written once finished; a rerun keeps the datasets already in --out
(same seed and episodes) and reads the planner files again. The oracle's episodes depend on the maze alone, so a
maze's navigate and stitch datasets share one run of them.
"""

import argparse
import os
import sys

from mcplanner import hardware
from mcplanner.data.registry import get_spec
from mcplanner.errors import UserError
from mcplanner.evaluation.oracle import evaluate_oracle
from mcplanner.storage import read_json, write_json

TASKS = (1, 2, 3, 4, 5)
MAZES = [f'pointmaze-{m}-{k}-v0' for m in ('medium', 'large', 'giant', 'teleport') for k in ('navigate', 'stitch')]


def planner_lengths(path, eval_seed, episodes, noisy_length):
    """{planner: {success, mean_length, length_over_data}} of a bench/planners.py file on the same episodes."""
    if not os.path.exists(path):
        return {}
    f = read_json(path)
    if (f['eval_seed'], f['episodes_per_task']) != (eval_seed, episodes):
        return {}
    return {
        name: {
            'overall_success_mean': row['overall_success_mean'],
            'mean_length': row['mean_length'],
            'length_over_data': row['mean_length'] / noisy_length,
            'seeds': row.get('seeds', f['seeds']),
        }
        for name, row in f['planners'].items()
    }


COLUMNS = ('model_out', 'routed', 'routed_smoothed16', 'routed_inverse_ahead8')


def markdown(out):
    """The datasets as a table: success % (mean episode), and each planner's mean episode over the data's."""
    head = ['dataset', 'oracle', 'oracle + data noise', *COLUMNS]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for name, d in out['datasets'].items():
        cells = [f'{r["overall_success"]:.1f} ({r["mean_length"]:.0f})' for r in d['oracles'].values()]
        for col in COLUMNS:
            r = d['planners'].get(col)
            if r is None:
                cells.append('-')
                continue
            cells.append(f'{r["overall_success_mean"]:.1f} ({r["mean_length"]:.0f}) {r["length_over_data"]:.2f}x')
        lines.append(f'| {name.removesuffix("-v0")} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def plot(path, out):
    """Mean episode per maze: the oracle, the data (oracle + noise) and the planners, grouped bars."""
    import matplotlib.pyplot as plt
    import numpy as np

    from mcplanner.evaluation.plots import save_png

    names = list(out['datasets'])
    series = {'oracle': [], 'oracle + data noise': [], **{c: [] for c in COLUMNS}}
    for name in names:
        d = out['datasets'][name]
        series['oracle'].append(d['oracles']['oracle']['mean_length'])
        series['oracle + data noise'].append(d['oracles']['oracle_data_noise']['mean_length'])
        for col in COLUMNS:
            series[col].append(d['planners'][col]['mean_length'] if col in d['planners'] else np.nan)
    fig, ax = plt.subplots(figsize=(11, 3.8))
    width = 0.8 / len(series)
    for k, (label, values) in enumerate(series.items()):
        ax.bar(np.arange(len(names)) + (k - len(series) / 2 + 0.5) * width, values, width, label=label)
    ax.set_xticks(np.arange(len(names)), [n.removeprefix('pointmaze-').removesuffix('-v0') for n in names])
    ax.set_ylabel('mean episode (steps; failures count 1,000)')
    ax.set_title(f"PointMaze, evaluation seed {out['eval_seed']}: the data's motion beside the planners'")
    ax.set_ylim(0, 1.2 * np.nanmax([v for values in series.values() for v in values]))  # room for the legend
    ax.legend(fontsize=7, ncol=len(series), loc='upper center')
    save_png(fig, path)


def oracle_rows(dataset, args):
    noise = get_spec(dataset).noise
    show = not args.no_progress
    return {
        'oracle': evaluate_oracle(dataset, TASKS, args.episodes, args.eval_seed, 0.0, show),
        'oracle_data_noise': evaluate_oracle(dataset, TASKS, args.episodes, args.eval_seed, noise, show),
    }


def with_planners(row, dataset, args):
    """The dataset's row with its planners' lengths read again (the planner files change; the oracle's do not)."""
    path = os.path.join(args.planners_dir, f'planners_{dataset}.json')
    planners = planner_lengths(path, args.eval_seed, args.episodes, row['oracles']['oracle_data_noise']['mean_length'])
    return {'oracles': row['oracles'], 'planners': planners, 'planners_file': path if planners else None}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--datasets', nargs='+', default=MAZES, help='PointMaze datasets (default: all eight)')
    p.add_argument('--eval-seed', type=int, default=1)
    p.add_argument('--episodes', type=int, default=50, help='episodes per task')
    p.add_argument('--planners-dir', default='docs/results', help='where planners_<dataset>.json are read')
    p.add_argument('--out', required=True)
    p.add_argument('--plot', default=None, help='PNG of the mean episodes (grouped bars per maze)')
    p.add_argument('--no-progress', action='store_true')
    args = p.parse_args(argv)
    for name in args.datasets:
        if get_spec(name).family != 'pointmaze':
            raise UserError(f'--datasets: {name} is no PointMaze dataset (the oracle steers a point); use {MAZES}')
    out = read_json(args.out) if os.path.exists(args.out) else {}
    if (out.get('eval_seed'), out.get('episodes_per_task')) != (args.eval_seed, args.episodes):
        out = {}
    out.update(
        command='python bench/oracle_rows.py ' + ' '.join(sys.argv[1:] if argv is None else argv),
        eval_seed=args.eval_seed,
        episodes_per_task=args.episodes,
        hardware=hardware.describe(),
    )
    out.setdefault('datasets', {})
    for name in args.datasets:
        if name not in out['datasets']:
            # The oracle's episodes are the maze's: a navigate and a stitch dataset of one maze share them.
            twin = next((k for k in out['datasets'] if get_spec(k).env_name == get_spec(name).env_name), None)
            oracles = out['datasets'][twin]['oracles'] if twin else oracle_rows(name, args)
            out['datasets'][name] = {'oracles': oracles}
        out['datasets'][name] = with_planners(out['datasets'][name], name, args)
        write_json(args.out, out)
        clean, noisy = out['datasets'][name]['oracles'].values()
        print(
            f'{name}: oracle {clean["overall_success"]:.1f}% ({clean["mean_length"]:.0f}), with the data noise '
            f'{noisy["overall_success"]:.1f}% ({noisy["mean_length"]:.0f})',
            flush=True,
        )
    print(markdown(out))
    if args.plot:
        plot(args.plot, out)


if __name__ == '__main__':
    try:
        main()
    except UserError as e:
        raise SystemExit(f'error: {e}') from None
