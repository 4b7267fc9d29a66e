"""CLI smoke runs on tiny data: help for every subcommand, data -> train -> eval -> report, clear errors."""

import json
import os
import subprocess
import sys

import pytest

from mcplanner import run_folder
from mcplanner.cli.main import main

SUBCOMMANDS = ['data', 'train', 'eval', 'plan', 'bench', 'report', 'run']


def cli(*args, env_dir=None):
    env = dict(os.environ)
    if env_dir:
        env['OGBENCH_DATA_DIR'] = env_dir
    return subprocess.run([sys.executable, '-m', 'mcplanner.cli.main', *args], capture_output=True, text=True, env=env)


@pytest.mark.parametrize('sub', SUBCOMMANDS)
def test_help(sub, capsys):
    with pytest.raises(SystemExit) as e:
        main([sub, '--help'])
    assert e.value.code == 0
    assert 'usage: mcplanner' in capsys.readouterr().out


def test_unknown_dataset_exits_nonzero_with_names(tmp_path):
    r = cli('data', 'make', 'pointmaze-huge-navigate-v0', '--dataset-dir', str(tmp_path))
    assert r.returncode == 2
    assert 'unknown dataset' in r.stderr and 'pointmaze-medium-navigate-v0' in r.stderr


def test_bad_override_lists_valid_keys(tmp_path, data_dir):
    r = cli(
        'train',
        'pointmaze-medium-navigate-v0',
        '--config',
        'tiny',
        '--set',
        'train.stepz=3',
        '--workdir',
        str(tmp_path),
        env_dir=data_dir,
    )
    assert r.returncode == 2 and 'train.steps' in r.stderr


def test_data_info(data_dir, capsys):
    assert main(['data', 'info', 'pointmaze-medium-navigate-v0', '--dataset-dir', data_dir]) == 0
    out = capsys.readouterr().out
    assert '4 episodes' in out and 'length 1001-1001' in out


@pytest.mark.slow
def test_end_to_end_tiny(tmp_path, data_dir, monkeypatch, capsys):
    monkeypatch.setenv('OGBENCH_DATA_DIR', data_dir)
    workdir = str(tmp_path / 'run')
    assert (
        main(['train', 'pointmaze-medium-navigate-v0', '--config', 'tiny', '--workdir', workdir, '--no-progress']) == 0
    )
    saved = json.load(open(os.path.join(workdir, 'config.json')))
    assert saved['name'] == 'tiny' and saved['dataset'] == 'pointmaze-medium-navigate-v0'
    assert (
        main(
            [
                'eval',
                'pointmaze-medium-navigate-v0',
                '--checkpoint',
                workdir,
                '--episodes',
                '1',
                '--tasks',
                '1',
                '--no-progress',
            ]
        )
        == 0
    )
    assert os.path.exists(os.path.join(workdir, 'eval', 'results.json'))
    assert main(['plan', 'pointmaze-medium-navigate-v0', '--checkpoint', workdir, '--task', '2']) == 0
    out = capsys.readouterr().out
    assert 'decision latency' in out and 'routed through' not in out
    routed = [
        '--set',
        'routing.waypoints=16',
        '--set',
        'routing.edge=8',
        '--set',
        'routing.line_of_sight=true',
    ]
    assert main(['plan', 'pointmaze-medium-navigate-v0', '--checkpoint', workdir, '--task', '2', *routed]) == 0
    assert 'routed through 16 waypoints' in capsys.readouterr().out  # the eval's first decision, graph and sight
    bad = ['--set', 'train.steps=1']  # training settings are fixed by the checkpoint
    assert main(['plan', 'pointmaze-medium-navigate-v0', '--checkpoint', workdir, '--task', '2', *bad]) == 2
    assert 'only planner.* and routing.* overrides apply to a trained run, not train.steps' in capsys.readouterr().err
    assert (
        main(['plan', 'pointmaze-medium-navigate-v0', '--checkpoint', workdir, '--start', '8,0', '--goal', '0,0']) == 2
    )  # (8, 0) is a wall cell of the medium maze
    results = str(tmp_path / 'results')
    assert main(['report', '--runs', str(tmp_path), '--results-dir', results]) == 0
    row = json.load(open(os.path.join(results, 'eval_pointmaze-medium-navigate-v0.json')))
    for key in (
        'dataset',
        'overall_success_mean',
        'overall_success_std',
        'per_task_success',
        'seeds',
        'episodes_per_task',
        'config',
        'command',
        'train_minutes',
        'eval_minutes',
    ):
        assert key in row


@pytest.mark.slow
def test_main_job_runs_with_the_critic_phase(tmp_path, data_dir, capsys):
    """`mcplanner run`: data (kept: present) -> critic phase -> GCTM -> eval (5 tasks) -> table."""
    workdir = str(tmp_path / 'main')
    args = ['run', '--config', 'tiny', '--dataset-dir', data_dir, '--workdir', workdir, '--eval-episodes', '1']
    assert main([*args, '--set', 'critic.steps=8', '--set', 'critic.batch_size=16', '--no-progress']) == 0
    out = capsys.readouterr().out
    assert 'exists' in out or 'kept' in out, out
    assert os.path.isdir(os.path.join(workdir, 'critic')) and os.path.exists(
        os.path.join(workdir, 'critic_metrics.csv')
    )
    r = json.load(open(os.path.join(workdir, 'eval', 'results.json')))
    assert set(r['per_task_success']) == {f'task{k}' for k in range(1, 6)} and r['episodes_per_task'] == 1
    assert '| pointmaze | medium-navigate-v0 |' in out
    job = json.load(open(run_folder.path(workdir, run_folder.MAIN_JOB)))
    assert set(job['minutes']) == {'data', 'train', 'eval'} and job['data'] == 'exists'
    assert job['minutes_total'] == pytest.approx(sum(job['minutes'].values()), abs=0.02)
    assert job['overall_success'] == r['overall_success_mean'] and job['training_resumed'] is False


def test_benchmark_provenance_records_the_exact_command(monkeypatch):
    from mcplanner import hardware

    monkeypatch.chdir(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    rec = hardware.provenance([os.path.abspath('bench/plan_bench.py'), '--configs', 'cpu', '--out', 'a b.json'])
    assert rec == {
        'hardware': hardware.describe(),
        'command': "python bench/plan_bench.py --configs cpu --out 'a b.json'",
    }
