"""The closed loop counts success exactly as the env reports it, and the eval smoke run on a tiny checkpoint."""

import dataclasses
import json
import os

import jax
import numpy as np
import pytest

from mcplanner.configs import PlannerConfig
from mcplanner.control import closed_loop
from mcplanner.control.hierarchy import Decision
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
        self.actions = getattr(self, 'actions', []) + [np.asarray(action)]
        self.t += 1
        success = self.succeed_at is not None and self.t >= self.succeed_at
        truncated = self.t >= self.limit
        return np.zeros(2, np.float32), float(success), success, truncated and not success, {'success': float(success)}


def _fake_planner(h, actions=None, route=0.0):
    """A hierarchical_plan stand-in whose dense plan has the given normalized actions [H, 2] (zeros) and whose
    route estimate is `route` steps for every env."""

    def fake_plan(pm, params, critic_params, obs, goal, rng, **kw):
        b = obs.shape[0]
        acts = jax.numpy.zeros((b, h, 2)) if actions is None else jax.numpy.broadcast_to(actions, (b, h, 2))
        p = Plan(
            jax.numpy.zeros((b, h, 2)),
            acts,
            jax.numpy.zeros((b, 5, h, 2)),
            jax.numpy.zeros(b),
            jax.numpy.zeros(b),
            jax.numpy.zeros(b),
            jax.numpy.zeros((b, 4)),
            jax.numpy.zeros((b, h, 4)),
        )
        return Decision(p, p, jax.numpy.ones(b, jax.numpy.int32), goal, jax.numpy.full(b, route))

    return fake_plan


def test_success_counted_as_env_reports(tiny_run, monkeypatch):
    trained = load_trained(tiny_run)
    monkeypatch.setattr(closed_loop, 'hierarchical_plan', _fake_planner(trained.config.model.horizon))
    envs = [ScriptedEnv(5, 20), ScriptedEnv(None, 20), ScriptedEnv(20, 20), ScriptedEnv(21, 20)]
    log = closed_loop.run_episodes(
        envs, [{}] * 4, trained, None, trained.config.planner, (1,), jax.random.PRNGKey(0), 20, show_progress=False
    )
    np.testing.assert_array_equal(log.success, [True, False, True, False])
    np.testing.assert_array_equal(log.length, [5, 20, 20, 20])


def test_action_gain_scales_then_clips_the_planned_actions(tiny_run, monkeypatch):
    trained = load_trained(tiny_run)
    h = trained.config.model.horizon
    planned = np.tile(np.array([[0.3, -0.2]], np.float32), (h, 1))
    planned[1] = [3.0, -4.0]  # beyond the box once denormalized and doubled
    monkeypatch.setattr(closed_loop, 'hierarchical_plan', _fake_planner(h, planned))
    pc = dataclasses.replace(trained.config.planner, action_gain=2.0, replan_every=h)
    env = ScriptedEnv(None, 3)
    closed_loop.run_episodes([env], [{}], trained, None, pc, (1,), jax.random.PRNGKey(0), 3, show_progress=False)
    expected = np.clip(2.0 * np.asarray(trained.normalizer.denorm_act(planned[:3])), -1.0, 1.0)
    np.testing.assert_allclose(np.stack(env.actions), expected, rtol=1e-6)
    assert np.abs(expected[1]).max() == 1.0  # the clip is exercised
    assert not np.allclose(expected[0], np.asarray(trained.normalizer.denorm_act(planned[:1]))[0])  # so is the gain


def test_eval_smoke_writes_results_and_plots(tiny_run, tmp_path):
    out = str(tmp_path / 'eval')
    s = evaluate_runs([tiny_run], out, (1, 2), 1, eval_seed=0, show_progress=False)
    with open(os.path.join(out, 'results.json')) as f:
        r = json.load(f)
    assert set(r['per_task_success']) == {'task1', 'task2'}
    assert 0.0 <= r['overall_success_mean'] <= 100.0 and r['episodes_per_task'] == 1
    for name in ('task1.png', 'task1_episodes.png', 'task2_episodes.png', 'success.png'):
        assert os.path.exists(os.path.join(out, 'plots', name)), name
    assert s['paper_mcplanner'] == 86
    with open(os.path.join(out, 'table.md')) as f:
        row = f.read().splitlines()[2]
    ours = f'{r["overall_success_mean"]:.0f} ±0'
    assert row == f'| pointmaze | medium-navigate-v0 | {ours} | 1 x 2 x 1 | 86 | 91 (GCIQL+TTGS) |'


def test_eval_smoke_with_the_waypoint_graph(tiny_run, tmp_path, data_dir):
    trained = load_trained(tiny_run)
    assert trained.critic_net is not None
    assert trained.dataset_dir == os.path.abspath(data_dir)  # the covering waypoints are drawn from its file
    pc = dataclasses.replace(
        trained.config.planner,
        waypoints=64,
        waypoint_edge=4,
        waypoint_reach=12,
        calibrate_steps=True,
        dense_value='progress',
        waypoint_draw='cover',
        avoid_jumps=True,  # medium has no teleporters: no discs, the data's step for travel_bound
        travel_bound=True,
        line_of_sight=True,
    )
    out = str(tmp_path / 'eval_graph')
    evaluate_runs([tiny_run], out, (1,), 2, eval_seed=0, planner_config=pc, show_progress=False)
    with open(os.path.join(out, 'results.json')) as f:
        r = json.load(f)
    assert r['planner']['waypoint_edge'] == 4 and r['planner']['waypoints'] == 64 and r['planner']['calibrate_steps']
    assert r['planner']['dense_value'] == 'progress' and r['planner']['waypoint_draw'] == 'cover'
    assert r['planner']['avoid_jumps'] and r['planner']['travel_bound']
    assert os.path.exists(os.path.join(tiny_run, 'waypoints_cover.npz'))  # drawn on first use, kept with the run
    assert r['planner']['line_of_sight'] and os.path.exists(os.path.join(tiny_run, 'support.npz'))
    assert r['runs'][0]['planner_calls'] > 0 and 0.0 <= r['overall_success_mean'] <= 100.0


def test_smooth_actions_is_a_centred_mean_that_shrinks_at_the_ends():
    a = np.array([[[0.0], [3.0], [6.0], [0.0], [3.0]]], np.float32)  # [1, 5, 1]
    np.testing.assert_array_equal(closed_loop.smooth_actions(a, 1), a)
    got = closed_loop.smooth_actions(a, 3)[0, :, 0]
    np.testing.assert_allclose(got, [1.5, 3.0, 3.0, 3.0, 1.5], rtol=1e-6)
    got4 = closed_loop.smooth_actions(a, 4)[0, :, 0]  # width 4: half 2 each side, as width 5
    np.testing.assert_allclose(got4, [3.0, 2.25, 2.4, 3.0, 3.0], rtol=1e-6)


def test_executed_gain_applies_only_while_the_route_outruns_the_steps_left():
    pc = PlannerConfig(action_gain=1.5)
    np.testing.assert_array_equal(closed_loop.executed_gain(pc, [0.0, 900.0], 100), [1.5, 1.5])  # fraction 0: always
    pc = PlannerConfig(action_gain=1.5, gain_route_fraction=0.8)
    np.testing.assert_array_equal(closed_loop.executed_gain(pc, [79.0, 80.0, 81.0, 500.0], 100), [1, 1, 1.5, 1.5])


def test_route_gain_is_what_the_env_receives(tiny_run, monkeypatch):
    trained = load_trained(tiny_run)
    h = trained.config.model.horizon
    planned = np.full((h, 2), 0.1, np.float32)
    monkeypatch.setattr(closed_loop, 'hierarchical_plan', _fake_planner(h, planned, route=3.0))
    pc = dataclasses.replace(trained.config.planner, action_gain=2.0, gain_route_fraction=0.5, replan_every=1)
    env = ScriptedEnv(None, 8)
    closed_loop.run_episodes([env], [{}], trained, None, pc, (1,), jax.random.PRNGKey(0), 8, show_progress=False)
    raw = np.asarray(trained.normalizer.denorm_act(planned[None]))[0, 0]
    assert 0.05 < np.abs(raw).max() < 0.5  # neither zero nor clipped at gain 2
    # Step t has 8 - t steps left: the route (3) outruns half of them from t = 3 on.
    gains = np.array([1, 1, 1, 2, 2, 2, 2, 2], np.float32)
    np.testing.assert_allclose(np.stack(env.actions), np.clip(gains[:, None] * raw, -1, 1), rtol=1e-6)


def test_action_smooth_is_what_the_env_receives(tiny_run, monkeypatch):
    trained = load_trained(tiny_run)
    h = trained.config.model.horizon
    planned = np.zeros((h, 2), np.float32)
    planned[0] = [0.9, -0.6]
    monkeypatch.setattr(closed_loop, 'hierarchical_plan', _fake_planner(h, planned))
    pc = dataclasses.replace(trained.config.planner, action_smooth=3, replan_every=h)
    env = ScriptedEnv(None, 2)
    closed_loop.run_episodes([env], [{}], trained, None, pc, (1,), jax.random.PRNGKey(0), 2, show_progress=False)
    raw = np.asarray(trained.normalizer.denorm_act(planned[None]))
    expected = closed_loop.smooth_actions(raw, 3)[0, :2]
    np.testing.assert_allclose(np.stack(env.actions), expected, rtol=1e-6)
    assert not np.allclose(expected, raw[0, :2])


def seed_result(seed, per_task, planner=None, runs=True):
    """A one-seed results.json as `mcplanner eval` writes it (with its runs) or as docs/results keeps it."""
    overall = float(np.mean(list(per_task.values())))
    run = {
        'per_task_success': per_task,
        'overall_success': overall,
        'train_seed': seed,
        'train_minutes': 50.0,
        'eval_minutes': 20.0,
    }
    result = {
        'dataset': 'pointmaze-large-navigate-v0',
        'overall_success_mean': overall,
        'overall_success_std': 0.0,
        'per_task_success': per_task,
        'seeds': [seed],
        'eval_seed': 0,
        'episodes_per_task': 50,
        'config': 'cpu',
        'planner': planner or {'waypoints': 2048},
        'command': f'mcplanner eval s{seed}',
        'train_minutes': [50.0],
        'eval_minutes': [20.0],
        'hardware': 'cpu box',
    }
    if runs:
        result['runs'] = [run]
    return result


def test_summary_percentages_carry_no_float_noise():
    from mcplanner.evaluation.protocol import percent
    from mcplanner.evaluation.report import summarize

    assert percent(100.0 * np.mean([True] * 28 + [False] * 22)) == 56.0  # a task's success, as evaluate stores it
    runs = [
        {'per_task_success': {'task1': p}, 'overall_success': p, 'train_seed': s, 'train_minutes': 1, 'eval_minutes': 1}
        for s, p in ((0, 90.8), (1, 65.6))
    ]
    s = summarize(runs, 'pointmaze-giant-stitch-v0', 'cpu', {}, 0, 50, 'c')
    assert s['overall_success_mean'] == 78.2 and s['overall_success_std'] == 12.6
    assert s['per_task_success'] == {'task1': 78.2} and s['per_task_success_std'] == {'task1': 12.6}


def test_merge_joins_seeds_as_one_multi_seed_eval(tmp_path):
    from mcplanner.errors import UserError
    from mcplanner.evaluation.merge import merge_results

    paths = []
    for seed, per_task, runs in (
        (0, {'task1': 100.0, 'task2': 80.0}, False),
        (1, {'task1': 60.0, 'task2': 40.0}, True),
    ):
        paths.append(str(tmp_path / f'seed{seed}.json'))
        with open(paths[-1], 'w') as f:
            json.dump(seed_result(seed, per_task, runs=runs), f)
    s = merge_results(paths, str(tmp_path / 'merged'), 'mcplanner report --merge')
    with open(tmp_path / 'merged' / 'results.json') as f:
        r = json.load(f)
    assert r['seeds'] == [0, 1] and r['overall_success_mean'] == 70.0 and r['overall_success_std'] == 20.0
    assert r['per_task_success'] == {'task1': 80.0, 'task2': 60.0}
    assert r['per_task_success_std'] == {'task1': 20.0, 'task2': 20.0}
    assert r['command'] == 'mcplanner eval s0; mcplanner eval s1; mcplanner report --merge'
    assert r['hardware'] == 'cpu box' and r['paper_mcplanner'] == 81 and s['eval_minutes'] == [20.0, 20.0]
    assert os.path.exists(tmp_path / 'merged' / 'plots' / 'success.png')
    from mcplanner.cli.main import main

    assert main(['report', '--merge', *paths]) == 2  # no --out
    assert main(['report', '--merge', *paths, '--out', str(tmp_path / 'cli')]) == 0
    with open(tmp_path / 'cli' / 'results.json') as f:
        assert json.load(f)['per_task_success'] == r['per_task_success']
    with pytest.raises(UserError, match='appear twice'):
        merge_results([paths[1], paths[1]], str(tmp_path / 'twice'), 'c')
    elsewhere = str(tmp_path / 'elsewhere.json')
    with open(elsewhere, 'w') as f:
        json.dump(seed_result(3, {'task1': 0.0, 'task2': 0.0}) | {'hardware': 'box B'}, f)
    assert merge_results([elsewhere, paths[0]], str(tmp_path / 'hw'), 'c')['hardware'] == 'box B / cpu box'
    other = str(tmp_path / 'other_planner.json')
    with open(other, 'w') as f:
        json.dump(seed_result(2, {'task1': 0.0, 'task2': 0.0}, planner={'waypoints': 4096}), f)
    with pytest.raises(UserError, match='differ in planner'):
        merge_results([paths[0], other], str(tmp_path / 'mixed'), 'c')
    with open(other, 'w') as f:
        f.write('{"truncated')
    with pytest.raises(UserError, match='other_planner.json is unreadable'):
        merge_results([paths[0], other], str(tmp_path / 'corrupt'), 'c')


def test_report_collects_the_newest_eval_per_dataset_and_names_a_corrupt_file(tmp_path, capsys, monkeypatch):
    from mcplanner.cli.main import main

    for name, seed, per_task in (('old', 0, {'task1': 10.0}), ('new', 1, {'task1': 90.0})):
        os.makedirs(tmp_path / 'runs' / name)
        with open(tmp_path / 'runs' / name / 'results.json', 'w') as f:
            json.dump(seed_result(seed, per_task), f)
    os.utime(tmp_path / 'runs' / 'old' / 'results.json', (0, 0))  # older than 'new'
    results = tmp_path / 'results'
    assert main(['report', '--runs', str(tmp_path / 'runs'), '--results-dir', str(results)]) == 0
    with open(results / 'eval_pointmaze-large-navigate-v0.json') as f:
        assert json.load(f)['overall_success_mean'] == 90.0
    os.makedirs(tmp_path / 'runs' / 'bad')
    with open(tmp_path / 'runs' / 'bad' / 'results.json', 'w') as f:
        f.write('{"cut')
    assert main(['report', '--runs', str(tmp_path / 'runs')]) == 2
    assert 'bad/results.json is unreadable' in capsys.readouterr().err
    # A file that goes between the search and the read (a run folder being cleaned up) is skipped, not an error.
    from mcplanner.cli import report_cmd

    os.remove(tmp_path / 'runs' / 'bad' / 'results.json')
    vanished = [str(tmp_path / 'runs' / 'gone' / 'results.json'), str(tmp_path / 'runs' / 'new' / 'results.json')]
    monkeypatch.setattr(report_cmd.glob, 'glob', lambda *a, **k: vanished)
    assert [r['overall_success_mean'] for r in report_cmd.collect(str(tmp_path / 'runs'))] == [90.0]
