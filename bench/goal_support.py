"""How many of the protocol's goals lie outside the data's support: per maze dataset and evaluation seed, the goals
(OGBench's tasks with the env's start/goal noise, drawn exactly as the evaluation draws them) whose xy bin of
routing/sight.py no training state visited, and how far each is from the nearest visited bin's centre. Such a goal
is in sight of no waypoint unless routing.goal_slack covers that gap (docs/DESIGN.md, "Goals beyond the data's
support").

    python bench/goal_support.py --datasets pointmaze-giant-navigate-v0 [...] [--eval-seeds 0 1] [--episodes 50]
        [--dataset-dir DIR] --out docs/results/goal_support.json

No run is needed: the data and the env.
"""

import argparse
import sys

import numpy as np

from mcplanner import hardware
from mcplanner.data import files
from mcplanner.data.registry import has_maze
from mcplanner.errors import UserError
from mcplanner.evaluation.protocol import make_eval_env, protocol_resets, seed_env_noise
from mcplanner.planners.routing import sight
from mcplanner.storage import write_json

TASKS = (1, 2, 3, 4, 5)


def support_gaps(occupied, origin, cell, xy):
    """xy [n, 2] -> (outside [n] bool: its bin unvisited, gap [n]: distance to the nearest visited bin's centre,
    0 where inside)."""
    xy = np.asarray(xy, np.float64)
    raw = sight.Sight(occupied, np.float32(origin), np.float32(cell), np.zeros(2, np.float32), np.ones(2, np.float32))
    outside = ~np.asarray(sight.in_sight(raw, xy, xy))  # a segment of zero length: the planner's test of one point
    centres = origin + (np.argwhere(occupied) + 0.5) * cell
    gap = np.linalg.norm(xy[:, None, :] - centres[None, :, :], axis=-1).min(axis=1)
    return outside, np.where(outside, gap, 0.0)


def protocol_goals(dataset, episodes, seed):
    """(goal xy [E, 2], task [E]) of the protocol's episodes in the evaluation's order: numpy's RNG seeded as
    the evaluation seeds it (protocol.seed_env_noise; a maze's episodes are one wave)."""
    env = make_eval_env(dataset)
    seed_env_noise(seed)
    goals, tasks = [], []
    for kw, task in protocol_resets(TASKS, episodes, seed):
        _, info = env.reset(**kw)
        goals.append(np.asarray(info['goal'][:2]))
        tasks.append(task)
    env.close()
    return np.asarray(goals), np.asarray(tasks)


def dataset_row(dataset, eval_seeds, episodes, dataset_dir):
    train, _ = files.load_pair(dataset, dataset_dir)
    occupied, origin = sight.grid(train['observations'][:, :2])
    row = {}
    for seed in eval_seeds:
        goals, tasks = protocol_goals(dataset, episodes, seed)
        outside, gap = support_gaps(occupied, origin, sight.CELL, goals)
        row[str(seed)] = {
            'per_task_outside': {f'task{t}': int(outside[tasks == t].sum()) for t in TASKS},
            'outside_fraction': float(outside.mean()),
            'max_gap': float(gap.max()),
        }
        print(
            f'{dataset} eval seed {seed}: {int(outside.sum())} of {len(goals)} goals outside, max gap {gap.max():.2f}'
        )
    return row


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--datasets', nargs='+', required=True)
    p.add_argument('--eval-seeds', nargs='+', type=int, default=[0, 1])
    p.add_argument('--episodes', type=int, default=50, help='per task (OGBench: 50)')
    p.add_argument('--dataset-dir', default=None)
    p.add_argument('--out', default=None, help='JSON path')
    args = p.parse_args(argv)
    for name in args.datasets:
        if not has_maze(name):
            raise UserError(f'--datasets {name}: goal support is measured on maze datasets (their xy); drop it')
    out = {
        'command': 'python bench/goal_support.py ' + ' '.join(sys.argv[1:] if argv is None else argv),
        'hardware': hardware.describe(),
        'episodes_per_task': args.episodes,
        'cell': sight.CELL,
        'datasets': {n: dataset_row(n, args.eval_seeds, args.episodes, args.dataset_dir) for n in args.datasets},
    }
    if args.out:
        write_json(args.out, out)
    return out


if __name__ == '__main__':
    try:
        main()
    except UserError as e:
        raise SystemExit(f'error: {e}') from None
