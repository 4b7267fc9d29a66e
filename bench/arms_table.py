"""One table from the per-run JSONs of bench/consistency_drift.py and bench/plan_validity.py (training arms).

    python bench/arms_table.py --arm NAME DRIFT.json VALIDITY.json [--arm ...] [--out FILE]

Prints a markdown row per arm: G(x1, 1, 0)'s and G(x_t, t, 0)'s (the next grid time below 1) action norms at stride
1, G(x1, 1, 0)'s RMS distance to the FM ODE's endpoint, and plan validity's action norms and keyframes in walls at
strides 1 / 4 / 16. `--out` writes the same numbers as JSON.
"""

import argparse
import json

from mcplanner.storage import write_json

STRIDES = ('1', '4', '16')


def arm_row(drift, validity):
    rows = drift['by_stride']['1']['rows']
    g = {k: validity['by_stride'][k]['G(x1,1,0)'] for k in STRIDES}
    return {
        'step': validity['step'],
        'ode_endpoint_action_norm': drift['by_stride']['1']['ode_endpoint_action_norm'],
        'jump_action_norm_t1': rows[0]['jump_action_norm'],
        'jump_action_norm_next_t': rows[1]['jump_action_norm'],
        'next_t': rows[1]['t'],
        'rms_to_ode_t1': rows[0]['rms_to_ode'],
        'action_norm_by_stride': {k: g[k]['mean_action_norm'] for k in STRIDES},
        'keyframes_in_walls_by_stride': {k: g[k]['keyframes_in_walls'] for k in STRIDES},
    }


def markdown(arms):
    head = (
        '| arm | step | G(x1, 1, 0) / G(x_t, t, 0) action norm, stride 1 | RMS to ODE at t = 1 | action norm, strides'
        ' 1 / 4 / 16 | keyframes in walls, strides 1 / 4 / 16 (%) |\n|---|---|---|---|---|---|'
    )
    lines = [head]
    for name, r in arms.items():
        norms = ' / '.join(f'{r["action_norm_by_stride"][k]:.2f}' for k in STRIDES)
        walls = ' / '.join(f'{100 * r["keyframes_in_walls_by_stride"][k]:.1f}' for k in STRIDES)
        lines.append(
            f'| {name} | {r["step"]} | {r["jump_action_norm_t1"]:.3f} / {r["jump_action_norm_next_t"]:.3f} |'
            f' {r["rms_to_ode_t1"]:.3f} | {norms} | {walls} |'
        )
    return '\n'.join(lines)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--arm', nargs=3, action='append', required=True, metavar=('NAME', 'DRIFT', 'VALIDITY'))
    p.add_argument('--out', default=None)
    args = p.parse_args()
    arms = {}
    for name, drift, validity in args.arm:
        with open(drift) as f, open(validity) as g:
            arms[name] = arm_row(json.load(f), json.load(g))
    print(markdown(arms))
    if args.out:
        write_json(args.out, {'arms': arms, 'sources': {n: [d, v] for n, d, v in args.arm}})


if __name__ == '__main__':
    main()
