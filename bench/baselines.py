"""Methods side by side on one dataset, each with the routing layer on and off, on the same evaluation episodes
(OGBench protocol):

    on   the run's own planner and routing (the `cpu` config's routing layer, the method's planner choices)
    off  the `paper` config's planning, no routing (for MCPlanner: Alg. 2 as published), the method's choices

    python bench/baselines.py pointmaze-medium-navigate-v0 --eval-seed 1 --out docs/results/baselines_D.json \\
        --runs mcplanner=runs/D/cpu-seed0,runs/D/cpu-seed1 diffuser=runs/D/diffuser-cpu-seed0

Several runs of one method (training seeds) are joined with commas. Each finished (method, routing, run)
evaluation is kept in --work, and a killed evaluation's finished episodes too, so the same command resumes; an
existing --out keeps the methods and routings this call does not evaluate.
"""

import argparse
import os
import sys
import time

from mcplanner import configs, hardware
from mcplanner.evaluation.protocol import evaluate
from mcplanner.evaluation.report import train_minutes
from mcplanner.storage import read_json, write_json
from mcplanner.training.components import load_trained

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import seed_summary  # noqa: E402

TASKS = (1, 2, 3, 4, 5)
ROUTING = {'on': None, 'off': 'paper'}  # -> the named config whose planning the evaluation takes (None: the run's)


def one_run(workdir, routing, episodes, seed, work):
    """One run's evaluation under `routing`, from --work when it finished before."""
    key = f'{os.path.abspath(workdir).strip("/").replace("/", "_")}_routing-{routing}_seed{seed}_ep{episodes}'
    done = read_json(os.path.join(work, f'{key}.json'))
    if done is not None:
        return done
    trained = load_trained(workdir)
    config = configs.planning_of(trained.config, None, ROUTING[routing])
    result, _, _ = evaluate(trained, TASKS, episodes, seed, config, False, progress_dir=os.path.join(work, key))
    result.pop('progress_file', None)
    result.update(train_seed=trained.config.train.seed, train_steps=trained.step, train_minutes=train_minutes(workdir))
    result['method'] = str(trained.config.train.method)
    write_json(os.path.join(work, f'{key}.json'), result)
    return result


def cell(results):
    return {
        **seed_summary(results),
        'seeds': [r['train_seed'] for r in results],
        'train_steps': [r['train_steps'] for r in results],
        'train_minutes': [r['train_minutes'] for r in results],
    }


def parse_runs(items):
    runs = {}
    for item in items:
        method, sep, dirs = item.partition('=')
        if not sep or method not in [m.value for m in configs.Method]:
            raise SystemExit(
                f'--runs {item!r}: expected METHOD=RUN[,RUN...] with METHOD one of '
                f'{", ".join(m.value for m in configs.Method)}'
            )
        runs[method] = dirs.split(',')
    return runs


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('dataset')
    p.add_argument('--runs', nargs='+', required=True, metavar='METHOD=RUN[,RUN...]')
    p.add_argument('--routing', nargs='+', default=list(ROUTING), choices=list(ROUTING))
    p.add_argument('--eval-seed', type=int, default=1, help='default 1: a seed no setting was tuned on')
    p.add_argument('--episodes', type=int, default=50, help='per task (OGBench: 50)')
    p.add_argument('--work', default='runs/evals/baselines', help='finished evaluations, kept for a rerun')
    p.add_argument('--out', required=True, help='JSON path')
    args = p.parse_args()
    t0 = time.time()
    out = read_json(args.out) or {'dataset': args.dataset, 'eval_seed': args.eval_seed, 'methods': {}}
    if (out['dataset'], out['eval_seed']) != (args.dataset, args.eval_seed):
        raise SystemExit(f'{args.out} holds {out["dataset"]} at eval seed {out["eval_seed"]}; pass another --out')
    os.makedirs(args.work, exist_ok=True)
    for method, workdirs in parse_runs(args.runs).items():
        for routing in args.routing:
            print(f'{method}, routing {routing}', flush=True)
            results = [one_run(w, routing, args.episodes, args.eval_seed, args.work) for w in workdirs]
            wrong = [r['train_seed'] for r in results if r['method'] != method]
            if wrong:
                raise SystemExit(f'--runs {method}=...: the runs of training seed(s) {wrong} are not {method} runs')
            entry = out['methods'].setdefault(method, {'routing': {}})
            entry['routing'][routing] = cell(results)
            print(f'  {entry["routing"][routing]["overall_success_mean"]:.1f}%', flush=True)
    out.update(episodes_per_task=args.episodes, wall_minutes_last_call=round((time.time() - t0) / 60, 2))
    out.update(hardware.provenance())
    write_json(args.out, out)


if __name__ == '__main__':
    main()
