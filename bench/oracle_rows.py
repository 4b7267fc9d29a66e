"""The data's own motion beside the planners: each maze dataset's collection rule on the protocol's episodes
(PointMaze: OGBench's oracle; AntMaze: the ant expert steered by it, evaluation/oracle.py), with the dataset's
action noise (PointMaze 0.5, AntMaze 0.2: how the data moves) and without it (the rule alone), next to the
planners of bench/planners.py on the same evaluation seed.

    python bench/oracle_rows.py [--datasets NAME ...] --eval-seed 1 [--episodes 50] [--expert runs/experts/ant]
        [--planners-dir docs/results] --out docs/results/oracle_rows.json [--plot docs/img/oracle_rows.png]

No run is needed: the oracle reads the env's own goal (AntMaze: and the expert under --expert, which each row
names with its step). Per dataset and oracle: per-task success, overall success,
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
from mcplanner.data.make import DEFAULT_EXPERT_DIRS
from mcplanner.data.registry import get_spec
from mcplanner.errors import UserError
from mcplanner.evaluation.oracle import evaluate_oracle
from mcplanner.storage import read_json, write_json

TASKS = (1, 2, 3, 4, 5)
MAZES = [f'pointmaze-{m}-{k}-v0' for m in ('medium', 'large', 'giant', 'teleport') for k in ('navigate', 'stitch')]
FAMILIES = ('pointmaze', 'antmaze')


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


COLUMNS = ('model_out', 'model_out_inverse', 'routed', 'routed_smoothed16', 'routed_inverse_ahead8')


def columns(out):
    """The planner columns that some dataset of `out` has, in COLUMNS' order."""
    return [c for c in COLUMNS if any(c in d['planners'] for d in out['datasets'].values())]


def markdown(out):
    """The datasets as a table: success % (mean episode), and each planner's mean episode over the data's."""
    cols = columns(out)
    head = ['dataset', 'oracle', 'oracle + data noise', *cols]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for name, d in out['datasets'].items():
        cells = [f'{r["overall_success"]:.1f} ({r["mean_length"]:.0f})' for r in d['oracles'].values()]
        for col in cols:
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

    names, cols = list(out['datasets']), columns(out)
    series = {'oracle': [], 'oracle + data noise': [], **{c: [] for c in cols}}
    for name in names:
        d = out['datasets'][name]
        series['oracle'].append(d['oracles']['oracle']['mean_length'])
        series['oracle + data noise'].append(d['oracles']['oracle_data_noise']['mean_length'])
        for col in cols:
            series[col].append(d['planners'][col]['mean_length'] if col in d['planners'] else np.nan)
    fig, ax = plt.subplots(figsize=(11, 3.8))
    width = 0.8 / len(series)
    for k, (label, values) in enumerate(series.items()):
        ax.bar(np.arange(len(names)) + (k - len(series) / 2 + 0.5) * width, values, width, label=label)
    ax.set_xticks(np.arange(len(names)), [n.removesuffix('-v0') for n in names], fontsize=7)
    ax.set_ylabel('mean episode (steps; failures count 1,000)')
    ax.set_title(f"Evaluation seed {out['eval_seed']}: the data's motion beside the planners'")
    ax.set_ylim(0, 1.2 * np.nanmax([v for values in series.values() for v in values]))  # room for the legend
    ax.legend(fontsize=7, ncol=len(series), loc='upper center')
    save_png(fig, path)


def oracle_rows(dataset, args):
    noise = get_spec(dataset).noise
    run = lambda n: evaluate_oracle(  # noqa: E731
        dataset, TASKS, args.episodes, args.eval_seed, n, not args.no_progress, expert_dir=args.expert
    )
    return {'oracle': run(0.0), 'oracle_data_noise': run(noise)}


def expert_of(oracles):
    """The expert folder a dataset's oracle rows steered (None for PointMaze, which needs none)."""
    return oracles['oracle'].get('expert', {}).get('dir')


def kept(out, name, args):
    """The oracle rows of `name`, or of its maze's other dataset, already in `out` with this run's expert (AntMaze)."""
    spec = get_spec(name)
    want = args.expert if spec.family == 'antmaze' else None
    for key, d in out['datasets'].items():
        # The oracle's episodes are the maze's: a navigate and a stitch dataset of one maze share them.
        if get_spec(key).env_name == spec.env_name and expert_of(d['oracles']) == want:
            return d['oracles']
    return None


def with_planners(row, dataset, args):
    """The dataset's row with its planners' lengths read again (the planner files change; the oracle's do not)."""
    path = os.path.join(args.planners_dir, f'planners_{dataset}.json')
    planners = planner_lengths(path, args.eval_seed, args.episodes, row['oracles']['oracle_data_noise']['mean_length'])
    return {'oracles': row['oracles'], 'planners': planners, 'planners_file': path if planners else None}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--datasets', nargs='+', default=MAZES, help='maze datasets (default: the eight PointMaze ones)')
    p.add_argument('--eval-seed', type=int, default=1)
    p.add_argument('--episodes', type=int, default=50, help='episodes per task')
    p.add_argument('--planners-dir', default='docs/results', help='where planners_<dataset>.json are read')
    p.add_argument('--out', required=True)
    p.add_argument('--plot', default=None, help='PNG of the mean episodes (grouped bars per maze)')
    p.add_argument('--expert', default=DEFAULT_EXPERT_DIRS['ant'], help='the ant expert the AntMaze rows steer')
    p.add_argument('--no-progress', action='store_true')
    args = p.parse_args(argv)
    for name in args.datasets:
        if get_spec(name).family not in FAMILIES:
            raise UserError(f'--datasets: {name} is no PointMaze or AntMaze dataset (the oracle follows a maze)')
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
        out['datasets'][name] = {'oracles': kept(out, name, args) or oracle_rows(name, args)}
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
