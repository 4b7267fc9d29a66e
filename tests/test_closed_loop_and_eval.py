"""The closed loop counts success as the env reports it; the evaluation protocol and report on a tiny run."""

import dataclasses
import functools
import json
import os

import gymnasium
import jax
import numpy as np
import pytest

from mcplanner import configs
from mcplanner.errors import UserError
from mcplanner.evaluation import progress
from mcplanner.evaluation.report import evaluate_runs
from mcplanner.planners import closed_loop
from mcplanner.planners.decision import Decision
from mcplanner.planners.mcplanner import Plan
from mcplanner.planners.planner import make_planner
from mcplanner.training.components import load_trained


class ScriptedEnv:
    """Reports success when the step count reaches `succeed_at` (terminating), else truncates at `limit`."""

    action_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)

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


def _fake_decide(h, actions=None, coarse_row0=False):
    """A planners.decision.decide stand-in whose dense plan has the given normalized actions [H, 2] (zeros);
    with `coarse_row0` the first row of each decision reports a subgoal from the coarse plan."""

    def fake(planner, obs, goal, rng, **kw):
        b = obs.shape[0]
        acts = jax.numpy.zeros((b, h, 2)) if actions is None else jax.numpy.broadcast_to(actions, (b, h, 2))
        z = jax.numpy.zeros(b)
        p = Plan(jax.numpy.zeros((b, h, 2)), acts, jax.numpy.zeros((b, 5, h, 2)), z, z, z, z[:, None], z[:, None, None])
        yes = jax.numpy.ones(b, bool)
        coarse_used = (jax.numpy.arange(b) == 0) & coarse_row0
        return Decision(p, p, jax.numpy.ones(b, jax.numpy.int32), goal, goal, z, yes, coarse_used)

    return fake


def _run(planner, trained, envs, max_steps):
    resets = [{}] * len(envs)
    return closed_loop.run_episodes(
        envs, resets, planner, trained.normalizer, jax.random.PRNGKey(0), max_steps, show_progress=False
    )


def test_success_counted_as_env_reports(tiny_run, monkeypatch):
    trained = load_trained(tiny_run)
    monkeypatch.setattr(closed_loop, 'decide', _fake_decide(trained.config.model.horizon))
    envs = [ScriptedEnv(5, 20), ScriptedEnv(None, 20), ScriptedEnv(20, 20), ScriptedEnv(21, 20)]
    log = _run(make_planner(trained), trained, envs, 20)
    np.testing.assert_array_equal(log.success, [True, False, True, False])
    np.testing.assert_array_equal(log.length, [5, 20, 20, 20])


def test_the_log_counts_the_decisions_that_used_the_coarse_plan(tiny_run, monkeypatch):
    trained = load_trained(tiny_run)
    monkeypatch.setattr(closed_loop, 'decide', _fake_decide(trained.config.model.horizon, coarse_row0=True))
    planner = make_planner(trained)
    planner = planner.replace(config=dataclasses.replace(planner.config, replan_every=8))
    log = _run(planner, trained, [ScriptedEnv(5, 20), ScriptedEnv(None, 20)], 20)
    # Decisions at steps 0 (both envs, row 0 coarse), 8 and 16 (the second env alone, row 0): 3 of 4.
    assert (log.planner_calls, log.coarse_used) == (3, 0.75)


def test_a_killed_run_resumes_with_the_episodes_it_finished(tiny_run, tmp_path, monkeypatch):
    """The first episode ends at step 3, and the run is killed there; the rerun with the stored episode leaves
    that env unstepped, runs the other two to their ends, and returns the stored record for the first."""
    trained = load_trained(tiny_run)
    monkeypatch.setattr(closed_loop, 'decide', _fake_decide(trained.config.model.horizon, coarse_row0=True))
    planner = make_planner(trained)
    path = str(tmp_path / 'episodes.npz')
    store = progress.EpisodeStore(path, every_s=0.0)

    class Killed(Exception):
        pass

    def add_then_die(records):
        store.add(records)
        raise Killed

    scripts = ((3, 20), (None, 12), (7, 20))

    def run(envs, **kw):
        key = jax.random.PRNGKey(0)
        return closed_loop.run_episodes(envs, [{}] * 3, planner, trained.normalizer, key, 20, False, **kw)

    with pytest.raises(Killed):
        run([ScriptedEnv(*s) for s in scripts], on_finish=add_then_die)
    saved = progress.EpisodeStore(path)  # as a new process reads it
    assert list(saved.episodes) == [0]
    envs = [ScriptedEnv(*s) for s in scripts]
    log = run(envs, finished=dict(saved.episodes), on_finish=saved.add)
    assert not hasattr(envs[0], 'actions') and len(envs[1].actions) == 12  # the finished env is not stepped
    np.testing.assert_array_equal(log.success, [True, False, True])
    np.testing.assert_array_equal(log.length, [3, 12, 7])
    assert sorted(saved.episodes) == [0, 1, 2]
    for key in closed_loop.FIRST_PLAN:
        np.testing.assert_array_equal(log.first_plan[key][0], saved.episodes[0][f'first_{key}'])
    assert log.first_plan['coarse_used'][1] and not log.first_plan['coarse_used'][2]  # the rerun's own decisions


def test_an_unreadable_progress_file_says_how_to_start_over(tmp_path):
    from mcplanner.errors import UserError

    path = tmp_path / 'episodes.npz'
    path.write_bytes(b'not an npz')
    with pytest.raises(UserError, match='delete it to run the evaluation from its first episode'):
        progress.EpisodeStore(str(path))


def test_action_gain_scales_then_clips_the_planned_actions(tiny_run, monkeypatch):
    trained = load_trained(tiny_run)
    h = trained.config.model.horizon
    planned = np.tile(np.array([[0.3, -0.2]], np.float32), (h, 1))
    planned[1] = [3.0, -4.0]  # beyond the box once denormalized and doubled
    monkeypatch.setattr(closed_loop, 'decide', _fake_decide(h, planned))
    planner = make_planner(trained)
    planner = planner.replace(config=dataclasses.replace(planner.config, action_gain=2.0, replan_every=h))
    env = ScriptedEnv(None, 3)
    _run(planner, trained, [env], 3)
    expected = np.clip(2.0 * np.asarray(trained.normalizer.denorm_act(planned[:3])), -1.0, 1.0)
    np.testing.assert_allclose(np.stack(env.actions), expected, rtol=1e-6)
    assert np.abs(expected[1]).max() == 1.0  # the clip is exercised
    assert not np.allclose(expected[0], np.asarray(trained.normalizer.denorm_act(planned[:1]))[0])  # so is the gain


def test_action_window_executes_the_mean_of_the_plan_s_next_actions(tiny_run, monkeypatch):
    trained = load_trained(tiny_run)
    h = trained.config.model.horizon
    planned = np.stack([np.linspace(-1.0, 1.0, h), np.linspace(0.5, -0.5, h) ** 2], axis=1).astype(np.float32)
    monkeypatch.setattr(closed_loop, 'decide', _fake_decide(h, planned))
    planner = make_planner(trained)
    config = dataclasses.replace(planner.config, action_window=4, replan_every=h, action_gain=1.0)
    env = ScriptedEnv(None, h)
    _run(planner.replace(config=config), trained, [env], h)
    raw = np.asarray(trained.normalizer.denorm_act(planned))
    expected = np.clip([raw[k : k + 4].mean(0) for k in range(h)], -1.0, 1.0)  # the last 3: as far as the plan goes
    np.testing.assert_allclose(np.stack(env.actions), expected, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(env.actions[-1], np.clip(raw[-1], -1.0, 1.0), rtol=1e-6)
    with pytest.raises(UserError, match='planner.action_window must be at least 1'):
        configs.apply_overrides(trained.config, {'planner.action_window': 0})


@pytest.mark.slow
def test_the_line_controller_executes_the_unit_vector_toward_the_target(tiny_run, monkeypatch):
    trained = load_trained(tiny_run)
    h = trained.config.model.horizon
    planned = np.full((h, 2), 0.7, np.float32)  # the model's actions, which the line controller ignores
    monkeypatch.setattr(closed_loop, 'decide', _fake_decide(h, planned))  # its subgoal: the goal (1, 1)
    env = ScriptedEnv(None, 3)  # the agent stays at (0, 0)
    closed_loop.run_episodes(
        [env], [{}], make_planner(trained), trained.normalizer, jax.random.PRNGKey(0), 3, False, controller='line'
    )
    np.testing.assert_allclose(np.stack(env.actions), np.full((3, 2), 1 / np.sqrt(2)), rtol=1e-6)
    with pytest.raises(ValueError, match='controller must be one of'):
        closed_loop.run_episodes([env], [{}], make_planner(trained), trained.normalizer, None, 3, False, 'oracle')


def test_the_protocol_executes_the_controller_it_is_given(tiny_run):
    from mcplanner.evaluation.protocol import evaluate

    trained = load_trained(tiny_run)
    _, model, _ = evaluate(trained, (1,), 1, 0, show_progress=False)
    _, line, _ = evaluate(trained, (1,), 1, 0, show_progress=False, controller='line')
    np.testing.assert_array_equal(model.paths[0][0], line.paths[0][0])  # the same episode
    assert not np.allclose(model.paths[0][1], line.paths[0][1])  # the first executed action differs


def test_the_same_evaluation_again_reads_its_finished_episodes(tiny_run, tmp_path):
    from mcplanner.evaluation.protocol import evaluate

    trained = load_trained(tiny_run)
    first, _, _ = evaluate(trained, (1,), 1, 0, show_progress=False, progress_dir=str(tmp_path))
    again, log, _ = evaluate(trained, (1,), 1, 0, show_progress=False, progress_dir=str(tmp_path))
    assert first['progress_file'] == again['progress_file'] and os.path.exists(first['progress_file'])
    assert (first['episodes_resumed'], again['episodes_resumed'], again['planner_calls']) == (0, 1, 0)
    assert again['episode_length'] == first['episode_length'] and again['per_task_success'] == first['per_task_success']
    other, _, _ = evaluate(trained, (1,), 1, 1, show_progress=False, progress_dir=str(tmp_path))
    assert other['episodes_resumed'] == 0  # another seed is another evaluation


def test_eval_smoke_writes_results_and_plots(tiny_run, tmp_path):
    out = str(tmp_path / 'eval')
    s = evaluate_runs([tiny_run], out, (1, 2), 1, eval_seed=0, show_progress=False)
    with open(os.path.join(out, 'results.json')) as f:
        r = json.load(f)
    assert set(r['per_task_success']) == {'task1', 'task2'}
    assert 0.0 <= r['overall_success_mean'] <= 100.0 and r['episodes_per_task'] == 1
    run = r['runs'][0]
    assert len(run['episode_success']) == len(run['episode_length']) == 2  # per episode, in protocol order
    assert np.mean(run['episode_length']) == run['mean_length']
    assert run['episodes_resumed'] == 0 and os.listdir(os.path.join(out, 'progress')) == []  # removed once written
    for name in ('task1.png', 'task1_episodes.png', 'task2_episodes.png', 'success.png'):
        assert os.path.exists(os.path.join(out, 'plots', name)), name
    assert s['paper_mcplanner'] == 86
    with open(os.path.join(out, 'table.md')) as f:
        row = f.read().splitlines()[2]
    ours = f'{r["overall_success_mean"]:.0f} ±0'
    assert row == f'| pointmaze | medium-navigate-v0 | {ours} | 1 x 2 x 1 | none | 86 | 91 (GCIQL+TTGS) |'


@pytest.mark.slow
def test_eval_smoke_with_the_routing_layer(tiny_run, tmp_path, data_dir):
    trained = load_trained(tiny_run)
    assert trained.critic_net is not None
    assert trained.dataset_dir == os.path.abspath(data_dir)  # the routing files are drawn from its file
    routing = {
        'routing.waypoints': 64,
        'routing.edge': 4,
        'routing.reach': 12,
        'routing.calibrate_steps': True,
        'routing.draw': 'cover',
        'routing.avoid_jumps': True,  # medium has no teleporters: no discs
        'routing.line_of_sight': True,
        'planner.dense_value': 'progress',
    }
    out = str(tmp_path / 'eval_graph')
    evaluate_runs([tiny_run], out, (1,), 2, eval_seed=0, overrides=routing, show_progress=False)
    with open(os.path.join(out, 'results.json')) as f:
        r = json.load(f)
    assert r['planner']['routing'] == {
        'waypoints': 64,
        'draw': 'cover',
        'reach': 12,
        'edge': 4,
        'hop_pool': 128,
        'calibrate_steps': True,
        'avoid_jumps': True,
        'jump_margin': 0.5,
        'line_of_sight': True,
        'goal_slack': 0.0,
        'sight_margin': 0.0,
    }
    assert r['planner']['dense_value'] == 'progress'
    for name in ('waypoints_cover.npz', 'support.npz', 'step_pairs.npz', 'gambles.npz'):  # drawn once, kept
        assert os.path.exists(os.path.join(tiny_run, 'routing', name)), name
    assert r['runs'][0]['planner_calls'] > 0 and 0.0 <= r['overall_success_mean'] <= 100.0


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
    # A file written before a routing key existed merges with one that records it off, not with one on.
    for key, on in (('goal_slack', 1.5), ('sight_margin', 0.5)):
        for value, merges in ((0.0, True), (on, False)):
            routed = [str(tmp_path / f'routed{s}_{key}_{value}.json') for s in (4, 5)]
            for s, path, routing in zip((4, 5), routed, ({'edge': 8}, {'edge': 8, key: value}), strict=True):
                with open(path, 'w') as f:
                    json.dump(seed_result(s, {'task1': 50.0, 'task2': 50.0}, planner={'routing': routing}), f)
            if merges:
                merge_results(routed, str(tmp_path / f'routed_{key}'), 'c')
            else:
                with pytest.raises(UserError, match='differ in planner'):
                    merge_results(routed, str(tmp_path / f'routed_{key}_on'), 'c')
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


def planners_file(path, planners, runs=('runs/a',), eval_seed=1):
    rows = {
        name: {'overall_success_mean': s, 'overall_success_std': sd, 'mean_length': length}
        for name, (s, sd, length) in planners.items()
    }
    out = {'dataset': 'pointmaze-giant-navigate-v0', 'eval_seed': eval_seed, 'episodes_per_task': 20}
    with open(path, 'w') as f:
        json.dump(out | {'seeds': list(range(len(runs))), 'checkpoints': list(runs), 'planners': rows}, f)
    return str(path)


def test_report_tabulates_planner_files_of_one_dataset_side_by_side(tmp_path, capsys):
    from mcplanner.cli.main import main

    a = planners_file(tmp_path / 'a.json', {'routed': (56.0, 0.0, 864.0), 'model_out': (90.0, 0.0, 432.0)})
    b = planners_file(tmp_path / 'b.json', {'routed_inverse': (85.5, 1.5, 540.0), 'as_published': (0, 0, 1000)})
    assert main(['report', '--planners', a, b, '--results-dir', str(tmp_path / 'docs')]) == 0
    row = (
        '| pointmaze-giant-navigate | 1 | 1 x 20 | 0.0 ±0.0 (1000) | 56.0 ±0.0 (864) | 85.5 ±1.5 (540) '
        '| 90.0 ±0.0 (432) | routed 2.00x, routed_inverse 1.25x |'
    )
    assert row in capsys.readouterr().out
    assert row in (tmp_path / 'docs' / 'planners_table.md').read_text()
    other = planners_file(tmp_path / 'c.json', {'routed': (50.0, 0.0, 900.0)}, eval_seed=0)
    assert main(['report', '--planners', a, other]) == 2
    assert 'measured on different episodes or seeds' in capsys.readouterr().err
    assert main(['report', '--planners', str(tmp_path / 'missing.json')]) == 2
    assert 'no such file' in capsys.readouterr().err


def test_results_rows_name_the_routing_features_they_planned_with():
    from mcplanner import configs
    from mcplanner.evaluation.tables import results_table, routing_features

    routed = dataclasses.asdict(configs.load('cpu', dataset='pointmaze-giant-navigate-v0').routing)
    assert routing_features({'routing': routed}) == '4096 waypoints, graph 8, sight, teleporters, step unit'
    kept = routed | {'sight_margin': 0.5, 'goal_slack': 1.5}
    assert routing_features({'routing': kept}) == (
        '4096 waypoints, graph 8, sight margin 0.5 goal slack 1.5, teleporters, step unit'
    )
    cube = dataclasses.asdict(configs.load('cpu', dataset='cube-single-play-v0').routing)
    assert routing_features({'routing': cube}) == '1024 waypoints, graph 8, step unit'
    assert routing_features({'routing': dataclasses.asdict(configs.load('paper').routing)}) == 'none'
    # results that keep the routing keys in the planner section
    assert (
        routing_features({'waypoints': 1024, 'waypoint_edge': 4, 'calibrate_steps': False}) == '1024 waypoints, graph 4'
    )
    row = {
        'dataset': 'cube-single-play-v0',
        'overall_success_mean': 40.0,
        'overall_success_std': 2.0,
        'seeds': [0, 1],
        'per_task_success': {f'task{t}': 40.0 for t in range(1, 6)},
        'episodes_per_task': 50,
        'planner': {'routing': cube},
    }
    assert '| cube | single-play-v0 | 40 ±2 | 2 x 5 x 50 | 1024 waypoints, graph 8, step unit | 45 | 72 (SAW) |' in (
        results_table([row])
    )


def test_large_envs_run_in_waves_whose_episodes_keep_the_protocols_order(tiny_run, tmp_path, monkeypatch):
    """Five episodes in waves of at most 2 envs (MAX_ENVS): each wave's envs are made when it starts, the merged
    log lists the episodes in the protocol's order, and the progress store numbers them from the first episode,
    so that the same evaluation again steps no env."""
    from mcplanner.evaluation import protocol

    trained = load_trained(tiny_run)
    monkeypatch.setattr(closed_loop, 'decide', _fake_decide(trained.config.model.horizon))
    scripts = [(3, 20), (None, 12), (7, 20), (None, 9), (5, 20)]
    made = []

    class ClosableEnv(ScriptedEnv):
        def close(self):
            self.closed = True

    def make_env(dataset):
        made.append(ClosableEnv(*scripts[len(made) % len(scripts)]))
        return made[-1]

    monkeypatch.setattr(protocol, 'make_eval_env', make_env)
    monkeypatch.setattr(protocol, 'MAX_ENVS', {'manipspace': 2})
    run = functools.partial(protocol.run_planned_episodes, make_planner(trained), trained, seed=0, max_steps=20)
    store = progress.EpisodeStore(str(tmp_path / 'episodes.npz'), every_s=0.0)
    log = protocol.run_in_waves(run, 'cube-single-play-v0', [{}] * 5, store, False, 'model')
    np.testing.assert_array_equal(log.success, [True, False, True, False, True])
    np.testing.assert_array_equal(log.length, [3, 12, 7, 9, 5])
    assert len(made) == 5 and all(env.closed for env in made) and sorted(store.episodes) == [0, 1, 2, 3, 4]
    assert log.first_plan['dense_actions'].shape[0] == 5 and log.planner_calls > 0

    again = protocol.run_in_waves(run, 'cube-single-play-v0', [{}] * 5, store, False, 'model')
    assert not any(hasattr(env, 'actions') for env in made[5:])  # every episode read back, none stepped
    np.testing.assert_array_equal(again.length, log.length)
    np.testing.assert_array_equal(again.success, log.success)
