"""Planners on the same runs and the same evaluation episodes (OGBench protocol), to measure the model's share of
the routed planner's success on a maze (PointMaze: as_published, routed, model_out; AntMaze: the rows below them):

    as_published  Alg. 2 alone: the `paper` config's planner, no routing (the run's model and critic)
    routed        the run's own planner and routing (the `cpu` config's: MCPlanner + the routing layer)
    model_out     the routed planner's decisions, but each step executes the unit vector toward the dense
                  level's target instead of the model's action (planners/closed_loop.py, controller 'line')
    as_published_inverse, routed_inverse
                  the same decisions as as_published / routed, each step executing the run's inverse-dynamics
                  model toward the dense plan's next state (planner.execute 'inverse'; the run needs RUN/inverse:
                  `mcplanner train NAME --workdir RUN --inverse-only`): the model's states without its actions
    routed_inverse_ahead8
                  routed_inverse aiming at the plan's state 8 steps ahead (planner.track_ahead 8, chosen on
                  giant-navigate's evaluation seed 0 among 1, 4 and 8: the same successes, 12% shorter episodes)
    as_published_ahead24
                  as_published_inverse aiming at the plan's state 24 steps ahead, as AntMaze's `cpu` preset
                  tracks: Alg. 2 alone, its states followed by the ant's tracker
    routed_smoothed16
                  routed, executing at each step the mean of the plan's own next 16 actions times 3, clipped to the
                  action box (planner.action_window 16, planner.action_gain 3; chosen on medium-stitch's evaluation
                  seed 0 among windows 4-24 and gains 1-4): the model's actions without their zig-zag
    routed_actions
                  the routed decisions executing the plan's own actions (planner.execute 'actions'): the
                  direct-action row beside a planning that executes through the inverse model (AntMaze's)
    model_out_inverse
                  the routed decisions, each step executing the inverse model toward the dense level's target
                  instead of the plan's state (controller 'target'): the model-out row where actions are torques
    mcplanner2    MCPlanner-2, the paper's two-model ablation (Sec. 5.3): as_published, its coarse level planned by a
                  second run's GCTM (--coarse-checkpoint, one per --checkpoint: trained on the coarse strides only,
                  `--set model.strides=[2,4,8,16]`) and its dense level by the --checkpoint run's (trained on
                  stride 1 only, `--set model.strides=[1]`), where MCPlanner's one model plans both levels
    routed_reach124, model_out_reach124
                  routed and a model-out row with the router's reach at 124 steps (four dense windows: the coarse
                  level plans the way to the waypoint) and without line of sight (the waypoint may lie round a
                  corner): the model-out row walks the inverse model toward the router's waypoint itself
                  (controller 'router'), never toward the coarse plan's subgoal. Where a straight line cannot go
    routed_goal_slack, model_out_goal_slack, routed_inverse_ahead8_goal_slack
                  routed, model_out and routed_inverse_ahead8 with routing.goal_slack 1.5: a goal beyond the data's
                  support (OGBench's goal noise) joins the waypoint graph (routing/sight.py; 1.5 covers the widest
                  gap on giant-navigate's evaluation seed 0, 0.96 units)
    routed_no_margin
                  routed with routing.sight_margin 0: segments in sight may graze the data's support (the `cpu`
                  config keeps 0.5 units from its edge on AntMaze giant and teleport, routing/sight.py)

--planning NAME takes the planner and routing of a named config (with its presets for the run's dataset) for the
rows that use the run's own. With --out, each finished planner is written at once and a killed run resumes: the
planners in --out (same dataset, seed, episodes and runs) are kept, the one in progress continues from its
finished episodes (kept in OUT.progress/).

    python bench/planners.py --checkpoint RUN [RUN ...] --eval-seed 1 [--episodes 50]
        --out docs/results/planners_pointmaze-medium-navigate-v0.json
    python bench/planners.py --merge A.json B.json --out F.json   (files of other training seeds, same episodes)
    python bench/planners.py --checkpoint LOW [LOW ...] --coarse-checkpoint HIGH [HIGH ...] --planners mcplanner2
        [--eval-out docs/results/eval_antmaze-medium-navigate-v0.json]

Writes per planner: per-task success (also per seed), overall mean +- std over the runs (training seeds), mean
episode length. --eval-out also writes one planner's row (--eval-row, default routed: the run's own planner) in
the schema of `mcplanner eval`'s results (docs/results/eval_<dataset>.json), training minutes read from the runs.
"""

import os
import sys
import time

import numpy as np

from mcplanner import configs, hardware, run_folder
from mcplanner.cli.report_cmd import KEYS
from mcplanner.evaluation.protocol import evaluate
from mcplanner.evaluation.report import planning_settings, summarize, train_minutes
from mcplanner.storage import read_json, write_json
from mcplanner.training.components import load_trained

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import run_parser, seed_summary  # noqa: E402

TASKS = (1, 2, 3, 4, 5)
INVERSE = {'planner.execute': 'inverse'}
SMOOTHED = {'planner.execute': 'actions', 'planner.action_window': 16, 'planner.action_gain': 3.0}
FAR = {'routing.reach': 124, 'routing.line_of_sight': False}  # waypoints beyond one dense window, round corners
GOAL_SLACK = {'routing.goal_slack': 1.5}  # a goal beyond the data's support is in sight from its last 1.5 units
PLANNERS = {  # name -> (named config whose planning it uses, or None for the run's own; controller; overrides)
    'as_published': ('paper', 'model', None),
    'routed': (None, 'model', None),
    'model_out': (None, 'line', None),
    'as_published_inverse': ('paper', 'model', INVERSE),
    'routed_inverse': (None, 'model', INVERSE),
    'routed_inverse_ahead8': (None, 'model', INVERSE | {'planner.track_ahead': 8}),
    'routed_smoothed16': (None, 'model', SMOOTHED),
    'as_published_ahead24': ('paper', 'model', INVERSE | {'planner.track_ahead': 24}),
    'routed_actions': (None, 'model', {'planner.execute': 'actions'}),
    'model_out_inverse': (None, 'target', INVERSE),
    'routed_reach124': (None, 'model', FAR),
    'model_out_reach124': (None, 'router', INVERSE | FAR),
    'routed_goal_slack': (None, 'model', GOAL_SLACK),
    'routed_no_margin': (None, 'model', {'routing.sight_margin': 0.0}),
    'model_out_goal_slack': (None, 'line', GOAL_SLACK),
    'routed_inverse_ahead8_goal_slack': (None, 'model', INVERSE | {'planner.track_ahead': 8} | GOAL_SLACK),
    'mcplanner2': ('paper', 'model', None),  # + planner.coarse_run: each run's --coarse-checkpoint
}
TWO_MODELS = ('mcplanner2',)
DEFAULT_PLANNERS = ('as_published', 'routed', 'model_out')


def one_planner(runs, named, controller, overrides, episodes, seed, progress_dir=None, coarse_runs=None):
    """One planner's row over the runs; each run's finished episodes are kept in `progress_dir` (when given)
    until the row is returned. `coarse_runs`: per run, the folder whose GCTM plans its coarse level."""
    per_run, progress_files = [], []
    for i, trained in enumerate(runs):
        own = {} if coarse_runs is None else {'planner.coarse_run': coarse_runs[i]}
        config = configs.planning_of(trained.config, {**(overrides or {}), **own}, named, trained.dataset)
        result, _, _ = evaluate(trained, TASKS, episodes, seed, config, False, controller, progress_dir=progress_dir)
        progress_files.append(result.pop('progress_file', None))
        per_run.append(result)
        print(f'  seed {trained.config.train.seed}: {result["overall_success"]:.1f}%', flush=True)
    return {
        **seed_summary(per_run),
        'per_seed_task_success': [r['per_task_success'] for r in per_run],
        'coarse_used_fraction': float(np.mean([r['coarse_used_fraction'] for r in per_run])),
        'named_config': named,
        'controller': controller,
        'overrides': overrides or {},
        **({} if coarse_runs is None else {'coarse_runs': list(coarse_runs)}),
    }, [f for f in progress_files if f]


def merge(paths):
    """bench/planners.py JSONs on the same dataset and episodes (other training seeds, or other planners of the
    same runs) -> one, each planner over the seeds that ran it (its own `seeds`)."""
    files = [read_json(f) for f in paths]
    keys = {(f['dataset'], f['eval_seed'], f['episodes_per_task']) for f in files}
    if len(keys) > 1:
        raise SystemExit(f'--merge: the files differ in (dataset, eval seed, episodes per task): {sorted(keys)}')
    rows = {}
    for name in dict.fromkeys(n for f in files for n in f['planners']):
        parts = [(f['seeds'], f['planners'][name]) for f in files if name in f['planners']]
        seeds = [x for s, _ in parts for x in s]
        if len(set(seeds)) < len(seeds):
            raise SystemExit(f'--merge: planner {name} has training seed(s) twice among {seeds}')
        rows[name] = _merged_planner(parts) | {'seeds': seeds}
    runs = dict.fromkeys((s, c) for f in files for s, c in zip(f['seeds'], f['checkpoints'], strict=True))
    return {
        **{k: files[0][k] for k in ('dataset', 'eval_seed', 'episodes_per_task')},
        'seeds': [s for s, _ in runs],
        'checkpoints': [c for _, c in runs],
        'planners': rows,
        'merged_from': {path: f['command'] for path, f in zip(paths, files, strict=True)},
        **hardware.provenance(),
    }


def _merged_planner(parts):
    """parts: (seeds, planner row) per file -> the row over all their seeds (means weighted by seed counts)."""
    n = np.array([len(s) for s, _ in parts], float)
    rows = [p for _, p in parts]
    weighted = lambda values: float(np.dot(n, values) / n.sum())  # noqa: E731
    per_seed = [x for p in rows for x in p['per_seed']]
    tasks = rows[0]['per_task_success']
    out = {
        'per_seed_task_success': [t for p in rows for t in seed_tasks(p)],
        **{k: v for k, v in rows[0].items() if k in ('named_config', 'controller', 'overrides')},
        'per_task_success': {t: weighted([p['per_task_success'][t] for p in rows]) for t in tasks},
        'overall_success_mean': float(np.mean(per_seed)),
        'overall_success_std': float(np.std(per_seed)),
        'per_seed': per_seed,
        'mean_length': weighted([p['mean_length'] for p in rows]),
        'eval_minutes': [m for p in rows for m in p['eval_minutes']],
    }
    if all('coarse_runs' in p for p in rows):  # mcplanner2: each seed's high-level run
        out['coarse_runs'] = [c for p in rows for c in p['coarse_runs']]
    if all('coarse_used_fraction' in p for p in rows):  # files written before the key existed lack it
        out['coarse_used_fraction'] = weighted([p['coarse_used_fraction'] for p in rows])
    return out


def seed_tasks(row):
    """A planner row's per-task success of each training seed (a one-seed row written without the key: its own)."""
    if 'per_seed_task_success' in row:
        return row['per_seed_task_success']
    if len(row['per_seed']) == 1:
        return [row['per_task_success']]
    raise SystemExit('--eval-out: a row of several seeds without per_seed_task_success; merge the per-seed files')


def eval_summary(planners_file, name):
    """Planner `name` of a planners file as `mcplanner eval` writes its results (report.summarize), with the
    training minutes and the planning settings read from the run folders."""
    if name not in planners_file['planners']:
        raise SystemExit(f'--eval-row {name}: the file has only {", ".join(planners_file["planners"])}')
    row = planners_file['planners'][name]
    seeds = row.get('seeds', planners_file['seeds'])
    folders = dict(zip(planners_file['seeds'], planners_file['checkpoints'], strict=True))
    runs = [
        {
            'train_seed': s,
            'workdir': folders[s],
            'train_minutes': train_minutes(folders[s]),
            'per_task_success': tasks,
            'overall_success': overall,
            'eval_minutes': minutes,
        }
        for s, tasks, overall, minutes in zip(seeds, seed_tasks(row), row['per_seed'], row['eval_minutes'], strict=True)
    ]
    saved = configs.from_dict(read_json(run_folder.path(folders[seeds[0]], run_folder.CONFIG)))
    planning = configs.planning_of(saved, row['overrides'], row['named_config'], planners_file['dataset'])
    measured = planners_file.get('merged_from', {}).values() or [planners_file['command']]
    summary = summarize(
        runs,
        planners_file['dataset'],
        saved.name,
        planning_settings(planning),
        planners_file['eval_seed'],
        planners_file['episodes_per_task'],
        ' && '.join(measured),
    )
    return {k: summary[k] for k in KEYS} | {'planners_row': name, 'mean_length': row['mean_length']}


def _resumed_rows(path, header):
    """The planners already in `path` when it was written for the same `header`, else none."""
    done = read_json(path) if path else None
    if done is None or any(done.get(k) != v for k, v in header.items()):
        return {}
    return done.get('planners', {})


def main():
    p = run_parser(__doc__, many=True, checkpoint_required=False)
    p.add_argument('--eval-seed', type=int, default=1, help='default 1: a seed no setting was tuned on')
    p.add_argument('--episodes', type=int, default=50, help='per task (OGBench: 50)')
    p.add_argument('--planners', nargs='+', default=list(DEFAULT_PLANNERS), choices=list(PLANNERS))
    p.add_argument(
        '--planning',
        default=None,
        choices=sorted(configs.NAMED),
        help="the rows that plan as the run does take this named config's planner and routing (default: the run's)",
    )
    p.add_argument(
        '--merge', nargs='+', default=None, metavar='JSON', help='join files of other seeds or planners into --out'
    )
    p.add_argument(
        '--coarse-checkpoint',
        nargs='+',
        default=None,
        metavar='RUN',
        help='mcplanner2: the high-level run of each --checkpoint (same order)',
    )
    p.add_argument('--eval-out', default=None, help="also write --eval-row in `mcplanner eval`'s results schema here")
    p.add_argument('--eval-row', default='routed', choices=list(PLANNERS), help='the planner --eval-out writes')
    args = p.parse_args()
    if args.merge:
        if not args.out:
            raise SystemExit('--merge needs --out F.json')
        merged = merge(args.merge)
        write_json(args.out, merged)
        if args.eval_out:
            write_eval(args, merged)
        return
    if not args.checkpoint:
        raise SystemExit('--checkpoint RUN [RUN ...] is required (or --merge A.json B.json --out F.json)')
    if args.eval_out and not args.out:
        raise SystemExit('--eval-out writes a row of the --out file: pass --out F.json too')
    two = [n for n in args.planners if n in TWO_MODELS]
    coarse = args.coarse_checkpoint
    if two and (coarse is None or len(coarse) != len(args.checkpoint)):
        raise SystemExit(f'--planners {" ".join(two)} needs --coarse-checkpoint with one run per --checkpoint')
    t0 = time.time()
    runs = [load_trained(d) for d in args.checkpoint]
    header = {
        'dataset': runs[0].dataset,
        'eval_seed': args.eval_seed,
        'episodes_per_task': args.episodes,
        'seeds': [r.config.train.seed for r in runs],
        'checkpoints': args.checkpoint,
        'checkpoint_steps': [r.step for r in runs],
    }
    rows = _resumed_rows(args.out, header)
    progress_dir = f'{args.out}.progress' if args.out else None
    for name in args.planners:
        if name in rows:
            print(f'{name}: {rows[name]["overall_success_mean"]:.1f}% (kept from {args.out})', flush=True)
            continue
        print(name, flush=True)
        named, controller, overrides = PLANNERS[name]
        row, finished = one_planner(
            runs,
            named or args.planning,
            controller,
            overrides,
            args.episodes,
            args.eval_seed,
            progress_dir,
            coarse if name in TWO_MODELS else None,
        )
        rows[name] = row
        print(f'{name}: {row["overall_success_mean"]:.1f} +- {row["overall_success_std"]:.1f}%', flush=True)
        if args.out:
            minutes = round((time.time() - t0) / 60, 2)
            write_json(args.out, {**header, 'planners': rows, 'wall_minutes': minutes, **hardware.provenance()})
            for path in finished:  # the row holds every episode now
                os.remove(path)
    if args.eval_out:  # the file holds every row, the ones kept from an earlier call included
        write_eval(args, read_json(args.out))


def write_eval(args, planners_file):
    """--eval-out: the --eval-row of `planners_file` (what --out holds) in the eval results schema."""
    written_by = hardware.provenance()['command']
    write_json(args.eval_out, eval_summary(planners_file, args.eval_row) | {'written_by': written_by})


if __name__ == '__main__':
    main()
