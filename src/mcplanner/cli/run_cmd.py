"""`mcplanner run`: the main job on the embedded default, data -> train -> eval -> report, resumable."""

import time

from mcplanner import hardware, run_folder
from mcplanner.cli.common import (
    add_config_args,
    command_line,
    config_from_args,
    default_workdir,
    print_eval_summary,
)
from mcplanner.data.make import default_workers, make_dataset
from mcplanner.evaluation.report import evaluate_runs
from mcplanner.storage import write_json
from mcplanner.training.loop import train


def add_parser(sub):
    p = sub.add_parser(
        'run',
        help='main job: generate data, train, evaluate, report (default: PointMaze medium)',
        description='Generate the dataset (kept if present), train with --config (resuming a killed '
        'run), evaluate under the OGBench protocol, and print the results table.',
    )
    p.add_argument('--dataset', default='pointmaze-medium-navigate-v0')
    p.add_argument('--episodes', type=int, default=None, help='dataset episodes (default: the published count)')
    add_config_args(p)
    p.add_argument('--workdir', default=None, help='default: runs/DATASET/CONFIG-seed0')
    p.add_argument('--dataset-dir', default=None)
    p.add_argument(
        '--eval-episodes',
        type=int,
        default=10,
        help='episodes per task (default: 10, so that the whole job fits in ~30 minutes on 2 CPU cores; '
        "OGBench's protocol is 50, as `mcplanner eval` does by default)",
    )
    p.add_argument('--no-progress', action='store_true')
    p.set_defaults(func=run)


def run(args):
    config = config_from_args(args, args.dataset)
    progress = not args.no_progress
    minutes, clock = {}, time.perf_counter()

    def stage_done(name):
        nonlocal clock
        now = time.perf_counter()
        minutes[name] = round((now - clock) / 60, 2)
        clock = now

    print(f'[1/3] data: {args.dataset}')
    made = make_dataset(
        args.dataset,
        args.dataset_dir,
        args.episodes,
        seed=0,
        command=command_line(),
        show_progress=progress,
        workers=default_workers(),
    )
    print(f'      {made["status"]}: {made["paths"][0]}')
    stage_done('data')
    workdir = args.workdir or default_workdir(args.dataset, config.name, config.train.seed)
    print(f'[2/3] train: {config.name} config, {config.train.steps} steps -> {workdir}')
    resume = run_folder.has_checkpoints(workdir)
    train(config, args.dataset, workdir, args.dataset_dir, resume=resume, show_progress=progress)
    stage_done('train')
    episodes = args.eval_episodes
    print(f'[3/3] eval: tasks {list(config.eval.tasks)}, {episodes} episodes each')
    out = run_folder.path(workdir, run_folder.EVAL)
    summary = evaluate_runs(
        [workdir], out, config.eval.tasks, episodes, config.eval.seed, None, command_line(), show_progress=progress
    )
    stage_done('eval')
    print_eval_summary(out, summary)
    write_stage_minutes(workdir, minutes, made['status'], resume, summary)
    return 0


def write_stage_minutes(workdir, minutes, data_status, resumed, summary):
    """`RUN/main_job.json`: this call's minutes per stage beside its success, so that the README's timing of the
    main job is a file the job wrote (a stage that found its output already there counts its check only)."""
    write_json(
        run_folder.path(workdir, run_folder.MAIN_JOB),
        {
            **hardware.provenance(),
            'minutes': minutes,
            'minutes_total': round(sum(minutes.values()), 2),
            'data': data_status,
            'training_resumed': resumed,
            'overall_success': summary['overall_success_mean'],
            'episodes_per_task': summary['episodes_per_task'],
        },
    )
