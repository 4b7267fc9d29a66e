"""The closed loop counts success exactly as the env reports it, and the eval smoke run on a tiny checkpoint."""

import json
import os

import jax
import numpy as np

from mcplanner.control import closed_loop
from mcplanner.evaluation.report import evaluate_runs
from mcplanner.planners.mcplanner import Plan
from mcplanner.training.components import load_trained


class ScriptedEnv:
    """Reports success when the step count reaches `succeed_at` (terminating), else truncates at `limit`."""

    def __init__(self, succeed_at, limit):
        self.succeed_at, self.limit, self.t = succeed_at, limit, 0

    def reset(self, **kw):
        self.t = 0
        return np.zeros(2, np.float32), {'goal': np.ones(2, np.float32)}

    def step(self, action):
        self.t += 1
        success = self.succeed_at is not None and self.t >= self.succeed_at
        truncated = self.t >= self.limit
        return np.zeros(2, np.float32), float(success), success, truncated and not success, {'success': float(success)}


def test_success_counted_as_env_reports(tiny_run, monkeypatch):
    trained = load_trained(tiny_run)
    h = trained.config.model.horizon

    def fake_plan(pm, params, critic_params, obs, goal, rng, **kw):
        b = obs.shape[0]
        p = Plan(
            jax.numpy.zeros((b, h, 2)),
            jax.numpy.zeros((b, h, 2)),
            jax.numpy.zeros((b, 5, h, 2)),
            jax.numpy.zeros(b),
            jax.numpy.zeros(b),
            jax.numpy.zeros(b),
            jax.numpy.zeros((b, 4)),
            jax.numpy.zeros((b, h, 4)),
        )
        return p, p, jax.numpy.ones(b, jax.numpy.int32), goal

    monkeypatch.setattr(closed_loop, 'hierarchical_plan', fake_plan)
    envs = [ScriptedEnv(5, 20), ScriptedEnv(None, 20), ScriptedEnv(20, 20), ScriptedEnv(21, 20)]
    log = closed_loop.run_episodes(
        envs, [{}] * 4, trained, None, trained.config.planner, (1,), jax.random.PRNGKey(0), 20, show_progress=False
    )
    np.testing.assert_array_equal(log.success, [True, False, True, False])
    np.testing.assert_array_equal(log.length, [5, 20, 20, 20])


def test_eval_smoke_writes_results_and_plots(tiny_run, tmp_path):
    out = str(tmp_path / 'eval')
    s = evaluate_runs([tiny_run], out, (1, 2), 1, eval_seed=0, show_progress=False)
    with open(os.path.join(out, 'results.json')) as f:
        r = json.load(f)
    assert set(r['per_task_success']) == {'task1', 'task2'}
    assert 0.0 <= r['overall_success_mean'] <= 100.0 and r['episodes_per_task'] == 1
    assert os.path.exists(os.path.join(out, 'plots', 'task1.png'))
    assert os.path.exists(os.path.join(out, 'table.md')) and s['paper_mcplanner'] == 86


def test_eval_smoke_with_the_waypoint_graph(tiny_run, tmp_path):
    import dataclasses

    trained = load_trained(tiny_run)
    assert trained.critic_net is not None
    pc = dataclasses.replace(trained.config.planner, waypoints=64, waypoint_edge=4, waypoint_reach=12)
    out = str(tmp_path / 'eval_graph')
    evaluate_runs([tiny_run], out, (1,), 2, eval_seed=0, planner_config=pc, show_progress=False)
    with open(os.path.join(out, 'results.json')) as f:
        r = json.load(f)
    assert r['planner']['waypoint_edge'] == 4 and r['planner']['waypoints'] == 64
    assert r['runs'][0]['planner_calls'] > 0 and 0.0 <= r['overall_success_mean'] <= 100.0
