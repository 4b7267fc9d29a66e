"""Plan validity of a trained cube run: do the plan's cubes move only where the gripper holds them?

    python bench/object_validity.py --checkpoint runs/cube-single-play-v0/cpu-seed0 [--out FILE]

A maze plan is invalid where it crosses a wall (bench/plan_validity.py); a cube plan is invalid where a cube
moves by itself. Queries are (start, goal, stride) of windows drawn from the validation split, as in
plan_validity. For each stride it compares the data, the straight-line prior, the one-step GCTM map G(x1, 1, 0),
the two-step chain G(G(x1, 1, 0.2), 0.2, 0) and a 20-step Euler integration of the FM denoiser on:
- `unheld_moves`: of consecutive keyframe pairs, the fraction where a cube moves more than 1 cm while the effector
  is more than 5 cm from it at both keyframes;
- `in_table`: the fraction of keyframes with a cube's centre below 1 cm (a resting cube's is at 2 cm);
- `start_error_m`, `end_error_m`: the cubes' mean distance at the first keyframe to the start's and at the last to
  the goal's (the query fixes both);
- `effector_start_error_m`: the same for the effector at the first keyframe;
- `mean_action_norm` (raw units).
"""

import sys

import numpy as np

from mcplanner import hardware
from mcplanner.data import objects
from mcplanner.data.registry import get_spec
from mcplanner.errors import UserError
from mcplanner.storage import write_json
from mcplanner.training.components import load_trained

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import validation_parser, validation_plans  # noqa: E402

MOVE_M, AWAY_M, TABLE_M = 0.01, 0.05, 0.01


def cube_validity(env_name, states, start, goal):
    """states [Q, H, D], start and goal [Q, D] (raw units) -> the module docstring's cube measures."""
    cube, eff = objects.cube_xyz(env_name, states), objects.effector_xyz(states)  # [Q, H, C, 3], [Q, H, 3]
    away = np.linalg.norm(cube - eff[:, :, None], axis=-1) > AWAY_M  # [Q, H, C]
    moved = np.linalg.norm(np.diff(cube, axis=1), axis=-1) > MOVE_M  # [Q, H - 1, C]
    unheld = moved & away[:, 1:] & away[:, :-1]
    return {
        'unheld_moves': float(unheld.any(-1).mean()),
        'in_table': float((cube[..., 2] < TABLE_M).any(-1).mean()),
        'start_error_m': float(np.linalg.norm(cube[:, 0] - objects.cube_xyz(env_name, start), axis=-1).mean()),
        'end_error_m': float(np.linalg.norm(cube[:, -1] - objects.cube_xyz(env_name, goal), axis=-1).mean()),
        'effector_start_error_m': float(np.linalg.norm(eff[:, 0] - objects.effector_xyz(start), axis=-1).mean()),
    }


def main():
    p = validation_parser(__doc__)
    args = p.parse_args()
    tm = load_trained(args.checkpoint, args.step)
    env_name = get_spec(tm.dataset).env_name  # cube-single-play-v0 -> cube-single-v0
    if objects.layout(env_name)[0] == 0:
        raise UserError(f'{tm.dataset} has no cubes; this bench measures cube plans (cube-single, cube-double, ...)')
    q = args.queries
    rows = {}
    for stride, b, name, states, acts in validation_plans(tm, args.dataset_dir, q):
        start, goal = tm.normalizer.denorm_obs(b.start), tm.normalizer.denorm_obs(b.goal)
        row = rows.setdefault(stride, {})[name] = cube_validity(env_name, states, start, goal)
        row['mean_action_norm'] = float(np.linalg.norm(acts, axis=-1).mean())
    for stride, by_name in rows.items():
        print(
            f'stride {stride:2d}: '
            + '  '.join(
                f'{k} {100 * r["unheld_moves"]:.0f}%/{100 * r["in_table"]:.0f}%'
                f' start {100 * r["start_error_m"]:.1f}cm |a| {r["mean_action_norm"]:.2f}'
                for k, r in by_name.items()
            )
        )
    print('(unheld cube moves / keyframes in the table, cubes at the first keyframe to the start, mean action norm)')
    out = {
        'checkpoint': args.checkpoint,
        'step': tm.step,
        'dataset': tm.dataset,
        'queries_per_stride': q,
        'thresholds_m': {'move': MOVE_M, 'away': AWAY_M, 'table': TABLE_M},
        'by_stride': rows,
        **hardware.provenance(),
    }
    if args.out:
        write_json(args.out, out)


if __name__ == '__main__':
    main()
