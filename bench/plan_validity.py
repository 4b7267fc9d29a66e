"""Plan validity of a trained PointMaze run: how many keyframes of generated plans fall inside walls.

    python bench/plan_validity.py --checkpoint runs/pointmaze-medium-navigate-v0/cpu-seed0 [--out FILE]

Queries are (start, goal, stride) of windows drawn from the validation split, so they are in distribution. For
each stride it compares the data itself, the straight-line prior, the one-step GCTM map G(x1, 1, 0), the
two-step chain G(G(x1, 1, 0.2), 0.2, 0) that plans use, and a 20-step Euler integration of the FM denoiser;
beside it, each one's mean action norm (raw units; the data's is its per-keyframe mean action): a model that
averages over paths it cannot tell apart plans shorter actions than the data's. At stride 1 also the norm of the
mean of the first REPLAN actions (what one decision's executed actions move the agent, per step, open loop): below
the mean norm where the actions zig-zag, as the data's noisy expert does.
"""

import sys

import numpy as np

from mcplanner import hardware
from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.evaluation.protocol import make_eval_env
from mcplanner.storage import write_json
from mcplanner.training.components import load_trained

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import REPLAN, validation_parser, validation_plans  # noqa: E402


def validity_rows(plans, geo):
    """{stride: {source: metrics}} of validation_plans' (stride, batch, source, states, actions) in raw units:
    the share of keyframes inside walls, of plans with one, the mean action norm and (stride 1) the norm of the
    mean of the first REPLAN actions."""
    rows = {}
    for stride, _, name, states, acts in plans:
        walls = geo.in_wall(states)
        row = rows.setdefault(stride, {})[name] = {
            'keyframes_in_walls': float(walls.mean()),
            'plans_touching_walls': float(walls.any(1).mean()),
            'mean_action_norm': float(np.linalg.norm(acts, axis=-1).mean()),
        }
        if stride == 1:
            row[f'net_action_norm_first_{REPLAN}'] = float(np.linalg.norm(acts[:, :REPLAN].mean(1), axis=-1).mean())
    return rows


def main():
    p = validation_parser(__doc__)
    args = p.parse_args()
    tm = load_trained(args.checkpoint, args.step)
    env = make_eval_env(tm.dataset)
    geo = MazeGeometry.from_env(env)
    env.close()
    rows = validity_rows(validation_plans(tm, args.dataset_dir, args.queries), geo)
    for stride, by_name in rows.items():
        print(
            f'stride {stride:2d}: '
            + '  '.join(
                f'{k} {100 * r["keyframes_in_walls"]:.0f}%/{100 * r["plans_touching_walls"]:.0f}%'
                f' |a| {r["mean_action_norm"]:.2f}'
                for k, r in by_name.items()
            )
        )
    print('(keyframes in walls / plans touching a wall, mean action norm)')
    if 1 in rows:
        key = f'net_action_norm_first_{REPLAN}'
        print(
            f'stride 1, norm of the mean of the first {REPLAN} actions: '
            + '  '.join(f'{k} {r[key]:.2f}' for k, r in rows[1].items())
        )
    out = {
        'checkpoint': args.checkpoint,
        'step': tm.step,
        'dataset': tm.dataset,
        'queries_per_stride': args.queries,
        'by_stride': rows,
        **hardware.provenance(),
    }
    if args.out:
        write_json(args.out, out)


if __name__ == '__main__':
    main()
