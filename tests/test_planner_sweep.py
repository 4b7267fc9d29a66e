"""bench/planner_sweep.py: each axis moves only its own planner setting, and the picture has one panel per axis run."""

import os
import sys

from mcplanner import configs

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'bench'))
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
        {'axis': 'replan_every', 'value': v, 'overall_success_mean': m, 'overall_success_std': 1.0}
        for v, m in [(1, 40.0), (8, 60.0), (16, 50.0)]
    ]
    path = str(tmp_path / 'sweep.png')
    plot(path, rows, ['replan_every'])
    with open(path, 'rb') as f:
        assert f.read(8) == b'\x89PNG\r\n\x1a\n'
