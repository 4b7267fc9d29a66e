"""Short-range control of a trained maze run: goals 1, 2 and 3 cells (BFS) from the start, in closed loop.

    python bench/last_mile.py --checkpoint RUN [--episodes 16] [--max-steps 150] [--set planner.KEY=VALUE] [--out F]
        [--plot FILE]

OGBench's tasks are long, but every episode ends with a short approach, and a planner that cannot reach a goal
one cell away fails however well it routes. For each distance, `--episodes` start/goal cell pairs drawn at random
(the env adds its own start noise), the run's planner (plus --set overrides) from the start to the goal for at
most `--max-steps` steps: the share that succeed (as the env reports it) and the median steps of the successes.
An expert covers one PointMaze cell (4 units) in about 25 steps. With --plot, the first eight episodes at one
cell: the executed path and the first dense plan.
"""

import sys

import numpy as np

from mcplanner import hardware
from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.evaluation.protocol import make_eval_env
from mcplanner.storage import write_json
from mcplanner.training.components import load_trained

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import planned_episodes, run_parser  # noqa: E402

DISTANCES = (1, 2, 3)


def draw_pairs(geometry, rng, per_distance):
    """[(start cell, goal cell, BFS distance)] with `per_distance` pairs at each of DISTANCES."""
    out = []
    for d in DISTANCES:
        while sum(1 for *_, k in out if k == d) < per_distance:
            start = geometry.free_cells[rng.integers(len(geometry.free_cells))]
            near = geometry.cells_at_distance(start, d)
            if near:
                out.append((tuple(start), tuple(near[rng.integers(len(near))]), d))
    return out


def plot(path, geometry, log, count=8):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from mcplanner.evaluation.plots import draw_maze, save_png

    fig, axes = plt.subplots(2, count // 2, figsize=(4 * count // 2, 8))
    for i, ax in enumerate(axes.flat):
        draw_maze(ax, geometry)
        p, plan = log.paths[i], log.first_plan['dense'][i]
        ax.plot(p[:, 0], p[:, 1], '-', color='tab:green' if log.success[i] else 'tab:red', lw=0.8, label='executed')
        ax.plot(plan[:, 0], plan[:, 1], '.-', color='tab:blue', ms=3, lw=0.5, label='first dense plan')
        ax.plot(*p[0, :2], 'ko')
        ax.plot(*log.goals[i][:2], '*', color='tab:blue', ms=12)
        c = p[0, :2]
        ax.set_xlim(c[0] - 8, c[0] + 8), ax.set_ylim(c[1] - 8, c[1] + 8)
        ax.set_title(f'{"success" if log.success[i] else "failure"} in {log.length[i]} steps', fontsize=9)
    axes.flat[0].legend(loc='lower left', fontsize=7)
    save_png(fig, path)


def main():
    p = run_parser(__doc__, overrides=True)
    p.add_argument('--episodes', type=int, default=16, help='start/goal pairs per distance')
    p.add_argument('--max-steps', type=int, default=150)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--plot', default=None)
    args = p.parse_args()
    tm = load_trained(args.checkpoint)
    env = make_eval_env(tm.dataset)
    geo = MazeGeometry.from_env(env)
    env.close()
    pairs = draw_pairs(geo, np.random.default_rng(args.seed), args.episodes)
    envs = [make_eval_env(tm.dataset) for _ in pairs]
    resets = [
        dict(seed=args.seed * 100_000 + i, options=dict(task_info=dict(init_ij=s, goal_ij=g)))
        for i, (s, g, _) in enumerate(pairs)
    ]
    log = planned_episodes(tm, args.set, envs, resets, args.seed, args.max_steps)
    dist = np.asarray([d for *_, d in pairs])
    rows = {}
    for d in DISTANCES:
        at, ok = dist == d, (dist == d) & log.success
        rows[str(d)] = {
            'success': float(log.success[at].mean()),
            'median_steps_of_successes': float(np.median(log.length[ok])) if ok.any() else None,
        }
        r = rows[str(d)]
        print(f'{d} cell(s): success {100 * r["success"]:.0f}%, median steps {r["median_steps_of_successes"]}')
    if args.plot:
        plot(args.plot, geo, log)
    if args.out:
        write_json(
            args.out,
            {
                'checkpoint': args.checkpoint,
                'dataset': tm.dataset,
                'step': tm.step,
                'episodes_per_distance': args.episodes,
                'max_steps': args.max_steps,
                'by_cells': rows,
                'overrides': args.set,
                **hardware.provenance(),
            },
        )


if __name__ == '__main__':
    main()
