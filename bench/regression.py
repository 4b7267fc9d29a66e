"""Fixed-seed regression check of the planner: a trained run, OGBench tasks 1-5 x 10 episodes, evaluation seed 0,
with the run's own planner and routing; every episode's success and length must equal the recorded ones.

    python bench/regression.py --checkpoint RUN --expect docs/results/regression_pointmaze-medium-navigate-v0.json
    python bench/regression.py --checkpoint RUN --record FILE      # write the reference instead

Exits 1, naming the first episodes that differ, when they are not identical. Planning is deterministic for a
fixed run, seed and machine kind (XLA's CPU code can differ across processor families), so a refactoring that
keeps behaviour gives the same episodes to the step.
"""

import sys
import time

from mcplanner import hardware
from mcplanner.evaluation.protocol import evaluate
from mcplanner.storage import read_json, write_json
from mcplanner.training.components import load_trained

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import run_parser  # noqa: E402

TASKS, EPISODES, SEED = (1, 2, 3, 4, 5), 10, 0


def episodes(checkpoint):
    t0 = time.time()
    trained = load_trained(checkpoint)
    result, _, _ = evaluate(trained, TASKS, EPISODES, SEED, show_progress=False)
    return {
        'checkpoint': checkpoint,
        'dataset': trained.dataset,
        'tasks': list(TASKS),
        'episodes_per_task': EPISODES,
        'eval_seed': SEED,
        'per_task_success': result['per_task_success'],
        'episode_success': result['episode_success'],
        'episode_length': result['episode_length'],
        'minutes': round((time.time() - t0) / 60, 2),
        **hardware.provenance(),
    }


def differences(got, expect):
    """Indices of the episodes whose success or length differ."""
    if len(got['episode_length']) != len(expect['episode_length']):
        return list(range(max(len(got['episode_length']), len(expect['episode_length']))))
    now = zip(got['episode_success'], got['episode_length'], strict=True)
    then = zip(expect['episode_success'], expect['episode_length'], strict=True)
    return [i for i, (a, b) in enumerate(zip(now, then, strict=True)) if a != b]


def main():
    p = run_parser(__doc__)
    p.add_argument('--expect', default=None, help='the recorded reference JSON')
    p.add_argument('--record', default=None, help='write the reference JSON here instead of checking')
    args = p.parse_args()
    got = episodes(args.checkpoint)
    if args.record:
        write_json(args.record, got)
        print(f'recorded {len(got["episode_length"])} episodes: {args.record}')
        return 0
    expect = read_json(args.expect)
    if expect is None:
        raise SystemExit(f'--expect {args.expect}: no such file; record one with --record')
    bad = differences(got, expect)
    if args.out:
        write_json(args.out, {**got, 'expect': args.expect, 'identical': not bad, 'differing_episodes': bad})
    if bad:
        print(f'{len(bad)} of {len(got["episode_length"])} episodes differ, first: {bad[:10]}')
        return 1
    print(f'identical: {len(got["episode_length"])} episodes, success {got["per_task_success"]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
