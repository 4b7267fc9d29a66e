"""Evaluate one or more trained runs (training seeds) and write results.json, table.md and PNG plots."""

import dataclasses
import glob
import os

import numpy as np

from mcplanner import configs, hardware, run_folder
from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.errors import UserError
from mcplanner.evaluation.plots import plot_episodes, plot_plan, plot_success_bars
from mcplanner.evaluation.protocol import evaluate, make_eval_env, percent
from mcplanner.evaluation.reference import PUBLISHED
from mcplanner.evaluation.tables import results_table
from mcplanner.storage import read_json, write_json, write_text
from mcplanner.training.components import load_trained


def train_minutes(workdir):
    """Wall minutes of all training calls of a run: GCTM (with any critic phase) and `--critic-only` calls. The
    GCTM's come from RUN/train_clock.json (up to the latest checkpoint, killed calls included) where the run has
    one, else from the calls' summaries (a killed call wrote none)."""
    clock = read_json(run_folder.path(workdir, run_folder.CLOCK))
    if clock is not None:
        total = clock['minutes']
    else:
        total = sum(read_json(p)['minutes_this_call'] for p in glob.glob(os.path.join(workdir, 'train_summary_*.json')))
    for path in glob.glob(os.path.join(workdir, 'critic_summary_*.json')):
        total += read_json(path)['critic_minutes_this_call']
    return round(total, 2)


def evaluate_runs(
    workdirs, out_dir, tasks, episodes_per_task, eval_seed=0, overrides=None, command=None, show_progress=True
):
    """Evaluates each run (a training seed) under the protocol with its own planner and routing plus `overrides`
    ('planner.KEY' / 'routing.KEY' -> value); writes results.json, table.md and plots under `out_dir`."""
    runs, plots_made, planning = [], [], None
    for w_idx, workdir in enumerate(workdirs):
        trained = load_trained(workdir)
        config = configs.planning_of(trained.config, overrides)
        this = {**dataclasses.asdict(config.planner), 'routing': dataclasses.asdict(config.routing)}
        if planning is not None and this != planning:
            raise UserError(
                f'{workdir} plans with other planner or routing settings than {workdirs[0]}; evaluate them '
                'separately, or make them equal with --set'
            )
        planning = this
        result, log, task_of = evaluate(trained, tasks, episodes_per_task, eval_seed, config, show_progress)
        result['workdir'] = workdir
        result['train_seed'] = trained.config.train.seed
        result['train_minutes'] = train_minutes(workdir)
        result['checkpoint_step'] = trained.step
        runs.append(result)
        if w_idx == 0 and trained.dataset.startswith('pointmaze'):
            env = make_eval_env(trained.dataset)
            geometry = MazeGeometry.from_env(env)
            env.close()
            for task in tasks:
                i = int(np.flatnonzero(task_of == task)[0])
                path = os.path.join(out_dir, 'plots', f'task{task}.png')
                fp = log.first_plan
                plot_plan(
                    path,
                    geometry,
                    log.paths[i][0],
                    log.goals[i],
                    coarse=fp['coarse'][i],
                    dense=fp['dense'][i],
                    executed=log.paths[i],
                    title=f'{trained.dataset} task {task}: {"success" if log.success[i] else "failure"} '
                    f'(coarse stride {int(fp["stride"][i])})',
                )
                plots_made.append(path)
                rows = np.flatnonzero(task_of == task)
                path = os.path.join(out_dir, 'plots', f'task{task}_episodes.png')
                plot_episodes(
                    path,
                    geometry,
                    [log.paths[r] for r in rows],
                    log.goals[rows],
                    log.success[rows],
                    title=f'{trained.dataset} task {task}',
                )
                plots_made.append(path)
    summary = summarize(runs, trained.dataset, trained.config.name, planning, eval_seed, episodes_per_task, command)
    write_summary(out_dir, summary)
    summary['plots'] = plots_made
    return summary


def summarize(runs, dataset, config_name, planner, eval_seed, episodes_per_task, command):
    """results.json's content: mean +- std over the training seeds' runs (one entry of `evaluate` each)."""
    per_task = {k: [r['per_task_success'][k] for r in runs] for k in runs[0]['per_task_success']}
    overall = [r['overall_success'] for r in runs]
    return {
        'dataset': dataset,
        'overall_success_mean': percent(np.mean(overall)),
        'overall_success_std': percent(np.std(overall)),
        'per_task_success': {k: percent(np.mean(v)) for k, v in per_task.items()},
        'per_task_success_std': {k: percent(np.std(v)) for k, v in per_task.items()},
        'seeds': [r['train_seed'] for r in runs],
        'eval_seed': eval_seed,
        'episodes_per_task': episodes_per_task,
        'config': config_name,
        'planner': planner,
        'command': command,
        'train_minutes': [r['train_minutes'] for r in runs],
        'eval_minutes': [round(r['eval_minutes'], 2) for r in runs],
        'runs': runs,
        'paper_mcplanner': PUBLISHED.get(dataset, (None,))[0],
        'best_published': PUBLISHED.get(dataset, (None, None))[1],
        'hardware': hardware.describe(),
    }


def write_summary(out_dir, summary):
    """results.json, table.md and plots/success.png of one summary."""
    os.makedirs(out_dir, exist_ok=True)
    write_json(os.path.join(out_dir, 'results.json'), summary)
    write_text(os.path.join(out_dir, 'table.md'), results_table([summary]))
    per_task = {k: [r['per_task_success'][k] for r in summary['runs']] for k in summary['per_task_success']}
    plot_success_bars(
        os.path.join(out_dir, 'plots', 'success.png'),
        per_task,
        f'{summary["dataset"]}: {summary["overall_success_mean"]:.0f}% over {len(summary["runs"])} seed(s)',
    )
