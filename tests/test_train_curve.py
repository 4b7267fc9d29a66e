"""bench/train_curve.py joins a run's planners row with its own plan-validity JSON, and refuses another run's."""

import os
import sys

import pytest

from mcplanner.errors import UserError

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'bench'))
import train_curve  # noqa: E402
from train_curve import curve_point  # noqa: E402


def _validity(run, step, walls):
    return {'checkpoint': run, 'step': step, 'by_stride': {'16': {'G(x1,1,0)': walls}}}


PLANNERS = {
    'checkpoints': ['runs/d/cpu-seed0', 'runs/d/cpu-seed1'],
    'seeds': [0, 1],
    'planners': {'as_published': {'per_seed': [28.4, 22.8], 'mean_length': 894.0}},
}


def test_a_point_takes_its_own_seeds_success_and_its_validity():
    walls = {'keyframes_in_walls': 0.333, 'mean_action_norm': 0.52}
    point = curve_point(PLANNERS, _validity('runs/d/cpu-seed1', 10000, walls))
    assert point == {
        'steps': 10000,
        'seed': 1,
        'run': 'cpu-seed1',
        'training': 'cpu',
        'overall_success': 22.8,
        'mean_length': None,  # a two-run row's mean length is not this run's own
        'keyframes_in_walls': {'16': 0.333},
        'action_norm': {'16': 0.52},
    }


def test_another_runs_validity_or_a_missing_row_is_refused():
    with pytest.raises(UserError, match='pair each run with its own'):
        curve_point(PLANNERS, _validity('runs/d/curve-seed0', 30000, {}))
    with pytest.raises(UserError, match='--planners as_published'):
        curve_point({**PLANNERS, 'planners': {}}, _validity('runs/d/cpu-seed0', 10000, {}))


def test_a_point_names_how_its_run_was_trained():
    validity = _validity('runs/d/cpu-seed0', 10000, {'keyframes_in_walls': 0.4, 'mean_action_norm': 0.7})
    assert curve_point(PLANNERS, validity, 'cpu + train.lambda_ode=1.0')['training'] == 'cpu + train.lambda_ode=1.0'


def test_a_point_of_one_or_four_values_is_a_usage_error(monkeypatch, capsys):
    monkeypatch.setattr(sys, 'argv', ['train_curve.py', '--point', 'planners.json', '--out', 'x.json'])
    with pytest.raises(SystemExit) as exit_info:
        train_curve.main()
    assert exit_info.value.code == 2
    assert 'PLANNERS VALIDITY [TRAINING]' in capsys.readouterr().err
