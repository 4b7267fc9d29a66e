"""Evaluate one or more trained runs (training seeds) and write results.json, table.md and PNG plots."""

import dataclasses
import glob
import os

import numpy as np

from mcplanner import configs, hardware, run_folder
from mcplanner.data import objects
from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.data.registry import get_spec, has_maze
from mcplanner.errors import UserError
from mcplanner.evaluation import frames
from mcplanner.evaluation.plots import plot_episodes, plot_frames, plot_object_errors, plot_plan, plot_success_bars
from mcplanner.evaluation.protocol import evaluate, make_eval_env, percent, protocol_resets
from mcplanner.evaluation.reference import PUBLISHED
from mcplanner.evaluation.tables import results_table
from mcplanner.storage import read_json, write_json, write_text
from mcplanner.training.components import load_trained


def train_minutes(workdir):
    """Wall minutes of all training calls of a run: GCTM (with any critic or inverse phase), `--critic-only` and
    `--inverse-only` calls. The GCTM's come from RUN/train_clock.json (up to the latest checkpoint, killed calls
    included) where the run has one, else from the calls' summaries (a killed call wrote none)."""
    clock = read_json(run_folder.path(workdir, run_folder.CLOCK))
    if clock is not None:
        total = clock['minutes']
    else:
        total = sum(read_json(p)['minutes_this_call'] for p in glob.glob(os.path.join(workdir, 'train_summary_*.json')))
    for phase in ('critic', 'inverse'):
        for path in glob.glob(os.path.join(workdir, f'{phase}_summary_*.json')):
            total += read_json(path)[f'{phase}_minutes_this_call']
    return round(total, 2)


def planning_settings(config):
    """A results file's `planner`: the method, the planner's settings and (under 'routing') the routing's, of a
    Config as `configs.planning_of` gives it."""
    return {
        'method': str(config.train.method),
        **dataclasses.asdict(config.planner),
        'routing': dataclasses.asdict(config.routing),
    }


def evaluate_runs(
    workdirs,
    out_dir,
    tasks,
    episodes_per_task,
    eval_seed=0,
    overrides=None,
    command=None,
    show_progress=True,
    planning=None,
    mesh=None,
):
    """Evaluates each run (a training seed) under the protocol with its own planner and routing (or those of the
    named config `planning`) plus `overrides` ('planner.KEY' / 'routing.KEY' -> value); writes results.json,
    table.md and plots under `out_dir`. Finished episodes are kept in `out_dir`/progress until then, so that the
    same command resumes a killed evaluation; `mesh` splits each decision's rows over its devices."""
    runs, plots_made, settings, progress_files = [], [], None, []
    for w_idx, workdir in enumerate(workdirs):
        trained = load_trained(workdir)
        config = configs.planning_of(trained.config, overrides, planning, trained.dataset)
        this = planning_settings(config)
        if settings is not None and this != settings:
            raise UserError(
                f'{workdir} plans with another method, planner or routing settings than {workdirs[0]}; evaluate '
                'them separately, or make the settings equal with --set'
            )
        settings = this
        result, log, task_of = evaluate(
            trained,
            tasks,
            episodes_per_task,
            eval_seed,
            config,
            show_progress,
            mesh=mesh,
            progress_dir=os.path.join(out_dir, 'progress'),
        )
        progress_files.append(result.pop('progress_file'))
        result['workdir'] = workdir
        result['train_seed'] = trained.config.train.seed
        result['train_minutes'] = train_minutes(workdir)
        result['checkpoint_step'] = trained.step
        if not has_maze(trained.dataset):
            errors = task_object_errors(trained.dataset, tasks, log, task_of)
            result['object_progress'] = object_progress(errors)
        runs.append(result)
        if w_idx == 0:
            if has_maze(trained.dataset):
                plots_made += maze_plots(out_dir, trained.dataset, tasks, log, task_of)
            else:
                plots_made += object_plots(out_dir, trained.dataset, errors, log, task_of)
                plots_made += frame_plots(
                    out_dir, trained.dataset, tasks, log, protocol_resets(tasks, episodes_per_task, eval_seed)
                )
    summary = summarize(runs, trained.dataset, trained.config.name, settings, eval_seed, episodes_per_task, command)
    write_summary(out_dir, summary)
    for path in progress_files:  # the results hold every episode now
        os.remove(path)
    summary['plots'] = plots_made
    return summary


def maze_plots(out_dir, dataset, tasks, log, task_of):
    """Per task: the first episode's first decision over its executed path, and every episode's path. Returns
    the PNG paths."""
    env = make_eval_env(dataset)
    geometry = MazeGeometry.from_env(env)
    env.close()
    made, fp = [], log.first_plan
    for task in tasks:
        rows = np.flatnonzero(task_of == task)
        i = int(rows[0])
        outcome = 'success' if log.success[i] else 'failure'
        made.append(os.path.join(out_dir, 'plots', f'task{task}.png'))
        plot_plan(
            made[-1],
            geometry,
            log.paths[i][0],
            log.goals[i],
            coarse=fp['coarse'][i] if fp['coarse_used'][i] else None,
            dense=fp['dense'][i],
            executed=log.paths[i],
            title=f'{dataset} task {task}: {outcome} (coarse stride {int(fp["stride"][i])})',
        )
        made.append(os.path.join(out_dir, 'plots', f'task{task}_episodes.png'))
        paths = [log.paths[r] for r in rows]
        plot_episodes(made[-1], geometry, paths, log.goals[rows], log.success[rows], title=f'{dataset} task {task}')
    return made


def task_object_errors(dataset, tasks, log, task_of):
    """{task: [each of its episodes' object_errors]} (data/objects.py), what the object plots and object_progress
    both read."""
    env_name = get_spec(dataset).env_name
    return {
        task: [objects.object_errors(env_name, log.paths[r], log.goals[r]) for r in np.flatnonzero(task_of == task)]
        for task in tasks
    }


def object_plots(out_dir, dataset, errors, log, task_of):
    """Per manipulation task: every episode's object-to-goal distances over time (`errors`: task_object_errors).
    Returns the PNG paths."""
    made = []
    for task, episodes in errors.items():
        made.append(os.path.join(out_dir, 'plots', f'task{task}_objects.png'))
        success = log.success[task_of == task]
        plot_object_errors(made[-1], episodes, success, objects.THRESHOLD, title=f'{dataset} task {task}')
    return made


def object_progress(errors):
    """Per manipulation task and object (`errors`: task_object_errors): the share of episodes that moved it and its
    mean closest distance to the goal (metres; buttons: how many are wrong), data/objects.episode_progress: what a
    row at 0% still shows."""
    out = {}
    for task, episodes in errors.items():
        progress = [objects.episode_progress(e) for e in episodes]
        out[f'task{task}'] = {
            label: {
                'moved': float(np.mean([e[label][0] for e in progress])),
                'closest_mean': float(np.mean([e[label][1] for e in progress])),
            }
            for label in progress[0]
        }
    return out


def frame_plots(out_dir, dataset, tasks, log, resets):
    """Per manipulation task: rendered frames of its first successful episode (else its first) beside the goal's
    rendering, replayed from the executed actions (evaluation/frames.py). Returns the PNG paths; none, with a
    printed reason, where MuJoCo cannot render here."""
    made = []
    for task in tasks:
        rows = [i for i, (_, t) in enumerate(resets) if t == task and len(log.actions[i]) == log.length[i]]
        if not rows:  # every episode was restored from a file that kept no actions
            continue
        i = next((r for r in rows if log.success[r]), rows[0])
        try:
            steps, images, goal, last = frames.replay(dataset, resets[i][0], log.actions[i])
        except frames.RenderUnavailable as e:
            print(f'frames not drawn: {e}')
            return made
        drift = float(np.abs(last - log.paths[i][-1]).max()) if last is not None else 0.0
        outcome = 'success' if log.success[i] else 'failure'
        made.append(os.path.join(out_dir, 'plots', f'task{task}_frames.png'))
        title = f'{dataset} task {task}, episode {i}: {outcome} in {log.length[i]} steps (replay drift {drift:.1e})'
        plot_frames(made[-1], steps, images, goal, title=title)
    return made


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
        'method': (planner or {}).get('method', 'mcplanner'),  # evaluations from before baselines: MCPlanner's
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
