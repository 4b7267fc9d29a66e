"""How an agent moves along its route: speed, stalls and zig-zag of closed-loop episodes of one OGBench task.

    python bench/episode_speed.py --checkpoint RUN --task 1 [--episodes 8] [--set planner.KEY=VALUE] [--out F]
        [--plot FILE]

A long route fails when the agent is too slow for the time limit, and that has two forms that success alone does
not tell apart: plans that zig-zag (the path is long for the ground it covers) and stalls (the agent pushes
against a wall). Per episode: success, length, mean speed (units per step), the share of steps slower than
SLOW, and the net displacement over 8-step blocks as a share of the path length (1: straight). The data's own
mean speed and net / path are printed beside them. With --plot, the paths on the maze.
"""

import sys

import numpy as np

from mcplanner import hardware
from mcplanner.data import files
from mcplanner.data.registry import get_spec
from mcplanner.evaluation.protocol import make_eval_env
from mcplanner.storage import write_json
from mcplanner.training.components import load_trained

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import planned_episodes, run_parser  # noqa: E402

SLOW = 0.05  # units per step; PointMaze's expert moves about 0.2
BLOCK = 8  # steps per block of the straightness measure (the default replanning interval)


def block_sums(xy):
    """xy [T, 2] -> (net displacement summed over whole BLOCK-step blocks, path length over the same steps)."""
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    n = (len(xy) - 1) // BLOCK
    if n == 0:
        return 0.0, 0.0
    net = np.linalg.norm(xy[BLOCK : n * BLOCK + 1 : BLOCK] - xy[: (n - 1) * BLOCK + 1 : BLOCK], axis=1).sum()
    return float(net), float(step[: n * BLOCK].sum())


def path_stats(path):
    """[T, obs] executed observations -> (mean speed, share of slow steps, net / path over BLOCK-step blocks)."""
    xy = np.asarray(path)[:, :2]
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    net, covered = block_sums(xy)
    return float(step.mean()), float((step < SLOW).mean()), net / covered if covered > 0 else 0.0


def data_motion(dataset, dataset_dir=None):
    """(mean speed, net / path over BLOCK-step blocks) of the dataset's own episodes, the bar for the agent's."""
    train, _ = files.load_pair(dataset, dataset_dir)
    xy, terminals = train['observations'][:, :2], train['terminals']
    step = np.linalg.norm(np.diff(xy, axis=0), axis=1)[terminals[:-1] == 0]
    sums = np.asarray([block_sums(e) for e in np.split(xy, np.flatnonzero(terminals)[:-1] + 1)])
    return float(step.mean()), float(sums[:, 0].sum() / max(sums[:, 1].sum(), 1e-12))


def plot(path, dataset, log):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from mcplanner.data.maze_geometry import MazeGeometry
    from mcplanner.evaluation.plots import draw_maze, save_png

    env = make_eval_env(dataset)
    env.reset(seed=0)
    fig, ax = plt.subplots(figsize=(8, 6))
    draw_maze(ax, MazeGeometry.from_env(env))
    env.close()
    for p, ok in zip(log.paths, log.success, strict=True):
        ax.plot(p[:, 0], p[:, 1], '-', color='tab:green' if ok else 'tab:red', lw=0.7)
        ax.plot(*p[-1, :2], 'kx', ms=5)
    ax.plot(*log.paths[0][0, :2], 'ko')
    ax.plot(*log.goals[0][:2], '*', color='tab:blue', ms=14)
    save_png(fig, path)


def main():
    p = run_parser(__doc__, overrides=True)
    p.add_argument('--task', type=int, default=1, choices=(1, 2, 3, 4, 5))
    p.add_argument('--episodes', type=int, default=8)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--plot', default=None)
    args = p.parse_args()
    tm = load_trained(args.checkpoint)
    envs = [make_eval_env(tm.dataset) for _ in range(args.episodes)]
    resets = [dict(seed=args.task * 1000 + i, options=dict(task_id=args.task)) for i in range(args.episodes)]
    limit = get_spec(tm.dataset).eval_max_steps
    log = planned_episodes(tm, args.set, envs, resets, args.seed, limit)
    rows = []
    for path, ok, n in zip(log.paths, log.success, log.length, strict=True):
        speed, slow, straight = path_stats(path)
        rows.append(
            {'success': bool(ok), 'length': int(n), 'speed': speed, 'slow_share': slow, 'net_per_path': straight}
        )
        outcome = 'success' if ok else 'failure'
        print(f'{outcome} in {n} steps: speed {speed:.3f}, slow {slow:.2f}, net/path {straight:.2f}')
    speed, straight = data_motion(tm.dataset, tm.dataset_dir)  # the folder the run trained from
    print(
        f'success {100 * log.success.mean():.0f}% of {args.episodes}; the data moves {speed:.3f} per step, '
        f'net/path {straight:.2f}'
    )
    if args.plot:
        plot(args.plot, tm.dataset, log)
    if args.out:
        write_json(
            args.out,
            {
                'checkpoint': args.checkpoint,
                'dataset': tm.dataset,
                'task': args.task,
                'episodes': rows,
                'success': float(log.success.mean()),
                'data_mean_speed': speed,
                'data_net_per_path': straight,
                'overrides': args.set,
                **hardware.provenance(),
            },
        )


if __name__ == '__main__':
    main()
