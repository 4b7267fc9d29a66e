"""bench/planner_sweep.py: each axis moves only its own planner setting, and the picture has one panel per axis run."""

import json
import os
import sys

import pytest

from mcplanner import configs
from mcplanner.errors import UserError

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'bench'))
import planner_sweep  # noqa: E402
from planner_sweep import AXES, DEFAULT_AXES, coarse_grid, plot, setting  # noqa: E402


def test_each_axis_moves_its_own_setting():
    base = configs.load('cpu')
    assert setting(base, 'replan_every', 4).planner == base.planner.__class__(
        **{**vars(base.planner), 'replan_every': 4}
    )
    assert setting(base, 'num_candidates', 32).planner.num_candidates == 32
    chain = setting(base, 'coarse_times', 5).planner
    assert chain.coarse_times == (0.8, 0.6, 0.4, 0.2, 0.0) and chain.endpoint == configs.Endpoint.CHAIN
    assert coarse_grid(2) == (0.5, 0.0)
    assert setting(base, 'replan_every', 16).routing == base.routing
    assert 'replan_every' in AXES and 'replan_every' not in DEFAULT_AXES


def test_plot_has_a_panel_per_axis(tmp_path):
    rows = [
        {'axis': 'replan_every', 'value': v, 'overall_success_mean': m, 'overall_success_std': 1.0, 'mean_length': n}
        for v, m, n in [(1, 40.0, 900.0), (8, 60.0, 700.0), (16, 50.0, 800.0)]
    ]
    path = str(tmp_path / 'sweep.png')
    plot(path, rows, ['replan_every'])
    with open(path, 'rb') as f:
        assert f.read(8) == b'\x89PNG\r\n\x1a\n'


def test_overlay_draws_sweeps_of_one_dataset_together_with_binomial_errors(tmp_path, monkeypatch):
    def sweep(name, means, dataset='antmaze-medium-navigate-v0'):
        rows = [
            {'axis': 'replan_every', 'value': v, 'overall_success_mean': m} for v, m in zip((1, 8), means, strict=True)
        ]
        out = {'dataset': dataset, 'eval_seed': 0, 'episodes_per_task': 4, 'checkpoints': ['r'], 'rows': rows}
        (tmp_path / name).write_text(json.dumps(out))
        return str(tmp_path / name)

    assert planner_sweep.binomial_se({'overall_success_mean': 50.0}, 100) == pytest.approx(5.0)
    assert planner_sweep.binomial_se({'overall_success_mean': 0.0}, 20) == 0.0
    a, b = sweep('a.json', (85.0, 75.0)), sweep('b.json', (0.0, 0.0))
    png = str(tmp_path / 'both.png')
    monkeypatch.setattr(
        sys, 'argv', ['planner_sweep.py', '--plot', a, b, '--labels', 'states', 'torques', '--out', png]
    )
    planner_sweep.main()
    with open(png, 'rb') as f:
        assert f.read(8) == b'\x89PNG\r\n\x1a\n'
    for argv, message in (
        (['--plot', a, b, '--labels', 'one', '--out', png], '2 files'),
        (['--plot', a, '--out', 'x.json'], 'needs --out F.png'),
        (['--plot', a, sweep('c.json', (1.0, 2.0), 'pointmaze-giant-navigate-v0'), '--out', png], 'different datasets'),
        (['--plot', str(tmp_path / 'gone.json'), '--out', png], 'no such file'),
    ):
        monkeypatch.setattr(sys, 'argv', ['planner_sweep.py', *argv])
        with pytest.raises(UserError, match=message):
            planner_sweep.main()


class _Run:
    config = configs.load('cpu')
    dataset = 'pointmaze-medium-navigate-v0'


def _sweep(monkeypatch, out, evaluated, fail_after=None, planning='paper', axes=('num_candidates', 'refine_steps')):
    """planner_sweep.main on a stand-in run, its evaluations recorded in `evaluated` (planner keys)."""

    def fake_evaluate(runs, config, episodes, eval_seed):
        if fail_after is not None and len(evaluated) == fail_after:
            raise KeyboardInterrupt  # the sweep killed here
        evaluated.append(planner_sweep.planner_key(config.planner))
        n = config.planner.num_candidates
        return {'planner': json.loads(evaluated[-1]), 'overall_success_mean': float(n), 'overall_success_std': 0.0}

    monkeypatch.setattr(planner_sweep, 'load_trained', lambda d: _Run())
    monkeypatch.setattr(planner_sweep, 'evaluate_setting', fake_evaluate)
    monkeypatch.setattr(planner_sweep, 'plot', lambda *a: None)
    argv = ['planner_sweep.py', '--checkpoint', 'runs/x', '--planning', planning, '--out', out]
    monkeypatch.setattr(sys, 'argv', [*argv, '--axes', *axes])
    planner_sweep.main()


def test_a_killed_sweep_reruns_only_the_settings_it_lacks(tmp_path, monkeypatch):
    out = str(tmp_path / 'sweep.json')
    first = []
    with pytest.raises(KeyboardInterrupt):
        _sweep(monkeypatch, out, first, fail_after=3)
    partial = json.load(open(out))
    # N 1, 4, 16 evaluated; the file also places N 16's setting (the base) as r 2
    assert len(first) == 3 and partial['complete'] is False and len(partial['rows']) == 4
    second = []
    _sweep(monkeypatch, out, second)
    done = json.load(open(out))
    # N 1 4 16 32, then r 0 2 4 with r 2 the base (N 16, r 2) already run: 6 settings, 3 of them the first time
    assert len(second) == 3 and not set(first) & set(second)
    assert done['complete'] is True and [r['value'] for r in done['rows']] == [1, 4, 16, 32, 0, 2, 4]
    assert done['rows'][2]['planner'] == done['rows'][5]['planner']  # the base setting, shared by both axes
    paper = configs.planning_of(_Run.config, named='paper').planner
    assert done['rows'][2]['planner'] == json.loads(planner_sweep.planner_key(paper))
    with pytest.raises(UserError, match='holds another sweep'):
        _sweep(monkeypatch, out, [], planning='run')


def test_a_rerun_on_other_axes_keeps_the_settings_the_file_held(tmp_path, monkeypatch):
    out = str(tmp_path / 'sweep.json')
    first, second, third = [], [], []
    _sweep(monkeypatch, out, first, axes=('refine_steps',))  # r 0, 2 (the base), 4
    with pytest.raises(KeyboardInterrupt):  # killed after its first new setting (N 1)
        _sweep(monkeypatch, out, second, fail_after=1, axes=('num_candidates', 'coarse_times'))
    held = json.load(open(out))['rows']
    # N 1, the base as N 16 and as K 5, then the first sweep's r 0 and r 4, which this plan does not hold
    assert len(first) == 3 and len(second) == 1 and len(held) == 5
    assert {json.dumps(r['planner'], sort_keys=True) for r in held} >= set(first + second)
    _sweep(monkeypatch, out, third, axes=('num_candidates', 'coarse_times'))
    done = json.load(open(out))
    assert len(third) == 4 and not set(third) & set(first + second)  # N 4, N 32, K 2, K 10
    assert [(r['axis'], r['value']) for r in done['rows']][:7] == [
        ('num_candidates', 1),
        ('num_candidates', 4),
        ('num_candidates', 16),
        ('num_candidates', 32),
        ('coarse_times', 2),
        ('coarse_times', 5),
        ('coarse_times', 10),
    ]
    assert len(done['rows']) == 9  # and r 0, r 4 from the first sweep, kept


def test_wall_minutes_count_the_earlier_calls_that_wrote_the_file(tmp_path, monkeypatch):
    out = str(tmp_path / 'sweep.json')
    with pytest.raises(KeyboardInterrupt):
        _sweep(monkeypatch, out, [], fail_after=2)
    partial = json.load(open(out))
    partial['wall_minutes'] = 7.5  # as if the killed call had run 7.5 minutes
    with open(out, 'w') as f:
        json.dump(partial, f)
    _sweep(monkeypatch, out, [])
    assert 7.5 <= json.load(open(out))['wall_minutes'] < 8.0
