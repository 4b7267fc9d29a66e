"""bench/planners.py --merge: per-seed planner files of one dataset joined, with exact means over the seeds."""

import json
import os
import sys

import pytest

from mcplanner import configs
from mcplanner.planners.closed_loop import CONTROLLERS

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'bench'))
from planners import PLANNERS, merge  # noqa: E402


def planner_row(success, tasks, length):
    return {
        'per_seed': [success],
        'per_task_success': tasks,
        'mean_length': length,
        'coarse_used_fraction': 0.0,
        'eval_minutes': [1.0],
        'controller': 'model',
        'overrides': {},
        'named_config': None,
    }


def write(tmp_path, name, seed, planners, episodes=50):
    out = {
        'dataset': 'pointmaze-giant-navigate-v0',
        'eval_seed': 1,
        'episodes_per_task': episodes,
        'seeds': [seed],
        'checkpoints': [f'runs/cpu-seed{seed}'],
        'command': f'python bench/planners.py {name}',
        'planners': planners,
    }
    (tmp_path / name).write_text(json.dumps(out))
    return str(tmp_path / name)


def test_merge_averages_over_seeds_and_keeps_each_planner_own_seeds(tmp_path):
    a = write(tmp_path, 'a.json', 0, {'routed': planner_row(50.0, {'task1': 40.0}, 900.0)})
    b = write(tmp_path, 'b.json', 1, {'routed': planner_row(70.0, {'task1': 60.0}, 700.0)})
    c = write(tmp_path, 'c.json', 0, {'model_out': planner_row(80.0, {'task1': 80.0}, 500.0)})
    m = merge([a, b, c])
    assert m['seeds'] == [0, 1] and m['checkpoints'] == ['runs/cpu-seed0', 'runs/cpu-seed1']
    routed = m['planners']['routed']
    assert routed['seeds'] == [0, 1] and routed['per_seed'] == [50.0, 70.0]
    assert (routed['overall_success_mean'], routed['overall_success_std']) == (60.0, 10.0)
    assert routed['per_task_success'] == {'task1': 50.0} and routed['mean_length'] == 800.0
    assert m['planners']['model_out']['seeds'] == [0]
    with pytest.raises(SystemExit, match='routed has training seed'):
        merge([a, a])
    with pytest.raises(SystemExit, match='differ in'):
        merge([a, write(tmp_path, 'd.json', 2, {}, episodes=20)])


def test_a_killed_planners_run_keeps_the_finished_planners_and_runs_the_rest(tmp_path, monkeypatch):
    import types

    import planners

    run = types.SimpleNamespace(
        dataset='antmaze-medium-navigate-v0',
        step=10000,
        config=types.SimpleNamespace(train=types.SimpleNamespace(seed=0)),
    )
    monkeypatch.setattr(planners, 'load_trained', lambda d: run)
    calls = []

    def fake_planner(runs, named, controller, overrides, episodes, seed, progress_dir, coarse_runs=None):
        calls.append((named, controller, progress_dir))
        finished = tmp_path / f'episodes_{len(calls)}.npz'
        finished.write_bytes(b'')
        row = planner_row(10.0 * len(calls), {'task1': 0.0}, 1.0)
        return row | {'overall_success_mean': 0.0, 'overall_success_std': 0.0}, [str(finished)]

    monkeypatch.setattr(planners, 'one_planner', fake_planner)
    out = str(tmp_path / 'ant.json')
    argv = ['planners.py', '--checkpoint', 'RUN', '--out', out, '--episodes', '2', '--planning', 'cpu', '--planners']
    monkeypatch.setattr(sys, 'argv', [*argv, 'routed'])
    planners.main()
    monkeypatch.setattr(sys, 'argv', [*argv, 'routed', 'model_out_inverse'])
    planners.main()  # routed is kept from the first call, not run again
    assert calls == [('cpu', 'model', f'{out}.progress'), ('cpu', 'target', f'{out}.progress')]
    written = json.load(open(out))
    assert set(written['planners']) == {'routed', 'model_out_inverse'} and written['episodes_per_task'] == 2
    assert not list(tmp_path.glob('episodes_*.npz'))  # each row's finished episodes are dropped once it is written
    monkeypatch.setattr(sys, 'argv', [*argv[:5], '--episodes', '3', '--planning', 'cpu', '--planners', 'routed'])
    planners.main()  # another episode count: nothing kept
    assert len(calls) == 3 and set(json.load(open(out))['planners']) == {'routed'}


def test_eval_out_writes_a_planner_row_in_the_eval_results_schema(tmp_path):
    """Per-seed files merged, then one row as `mcplanner eval` writes results: per-task std over the seeds,
    training minutes from each run folder, the planning settings of the run's config with the row's overrides."""
    from mcplanner import configs
    from mcplanner.cli.report_cmd import KEYS
    from planners import eval_summary

    for seed, minutes in ((0, 60.0), (1, 90.5)):
        run = tmp_path / 'runs' / f'cpu-seed{seed}'
        run.mkdir(parents=True)
        config = configs.load('cpu', dataset='antmaze-medium-navigate-v0').to_dict()
        (run / 'config.json').write_text(json.dumps(config | {'dataset': 'antmaze-medium-navigate-v0'}))
        (run / 'train_clock.json').write_text(json.dumps({'minutes': minutes}))
    row = planner_row(70.0, {'task1': 60.0, 'task2': 80.0}, 600.0) | {'overrides': {'planner.replan_every': 4}}
    a = write(tmp_path, 'a.json', 0, {'routed': row})
    b = write(tmp_path, 'b.json', 1, {'routed': row | planner_row(90.0, {'task1': 100.0, 'task2': 80.0}, 400.0)})
    merged = merge([a, b])
    merged['checkpoints'] = [str(tmp_path / 'runs' / f'cpu-seed{s}') for s in (0, 1)]
    merged['dataset'] = 'antmaze-medium-navigate-v0'
    out = eval_summary(merged, 'routed')
    assert set(KEYS) <= set(out) and out['planners_row'] == 'routed'
    assert (out['overall_success_mean'], out['overall_success_std']) == (80.0, 10.0)
    assert out['per_task_success'] == {'task1': 80.0, 'task2': 80.0}
    assert out['per_task_success_std'] == {'task1': 20.0, 'task2': 0.0}
    assert out['train_minutes'] == [60.0, 90.5] and out['eval_seed'] == 1 and out['config'] == 'cpu'
    assert out['planner']['replan_every'] == 4 and out['planner']['execute'] == 'inverse'  # the ant's preset kept
    assert out['command'] == 'python bench/planners.py a.json && python bench/planners.py b.json'
    assert out['paper_mcplanner'] == 72 and out['best_published'] == 96
    with pytest.raises(SystemExit, match='has only routed'):
        eval_summary(merged, 'model_out')


def test_eval_out_without_out_is_refused_before_any_run_is_loaded(monkeypatch):
    import planners

    monkeypatch.setattr(planners, 'load_trained', lambda d: pytest.fail('a run was loaded'))
    monkeypatch.setattr(sys, 'argv', ['planners.py', '--checkpoint', 'RUN', '--eval-out', 'eval.json'])
    with pytest.raises(SystemExit, match='pass --out F.json too'):
        planners.main()


def test_mcplanner2_pairs_each_run_with_its_coarse_run_and_is_refused_without(monkeypatch, tmp_path):
    import types

    import planners

    monkeypatch.setattr(planners, 'load_trained', lambda d: pytest.fail('a run was loaded'))
    argv = ['planners.py', '--checkpoint', 'LOW0', 'LOW1', '--planners', 'mcplanner2']
    for extra in ([], ['--coarse-checkpoint', 'HIGH0']):
        monkeypatch.setattr(sys, 'argv', [*argv, *extra])
        with pytest.raises(SystemExit, match='needs --coarse-checkpoint with one run per --checkpoint'):
            planners.main()
    runs = {
        d: types.SimpleNamespace(dataset='pointmaze-medium-navigate-v0', step=10, config=None) for d in ('LOW0', 'LOW1')
    }
    for i, r in enumerate(runs.values()):
        r.config = types.SimpleNamespace(train=types.SimpleNamespace(seed=i))
    monkeypatch.setattr(planners, 'load_trained', runs.__getitem__)
    seen = []

    def fake_planner(runs, named, controller, overrides, episodes, seed, progress_dir, coarse_runs=None):
        seen.append((named, coarse_runs))
        return planner_row(0.0, {'task1': 0.0}, 1.0) | {'overall_success_mean': 0.0, 'overall_success_std': 0.0}, []

    monkeypatch.setattr(planners, 'one_planner', fake_planner)
    out = str(tmp_path / 'two.json')
    monkeypatch.setattr(sys, 'argv', [*argv, '--coarse-checkpoint', 'HIGH0', 'HIGH1', '--out', out])
    planners.main()
    assert seen == [('paper', ['HIGH0', 'HIGH1'])]  # Alg. 2 alone, each run's coarse level from its own pair


def test_merge_keeps_each_seeds_coarse_run(tmp_path):
    rows = [planner_row(s, {'task1': s}, 1.0) | {'coarse_runs': [f'HIGH{i}']} for i, s in enumerate((10.0, 30.0))]
    files = [write(tmp_path, f'{i}.json', i, {'mcplanner2': row}) for i, row in enumerate(rows)]
    assert merge(files)['planners']['mcplanner2']['coarse_runs'] == ['HIGH0', 'HIGH1']


def test_every_planner_row_resolves_to_its_planning_on_the_ant():
    """Each row's (named config, controller, overrides) gives a valid planning for an AntMaze run: rows of the
    `paper` config plan without routing, the rest with the run's, and the tracked rows aim where they say."""
    dataset = 'antmaze-medium-navigate-v0'
    run = configs.load('cpu', dataset=dataset)
    for name, (named, controller, overrides) in PLANNERS.items():
        planning = configs.planning_of(run, overrides, named, dataset)
        assert controller in CONTROLLERS, name
        assert (planning.routing.waypoints == 0) == (named == 'paper'), name
    alone = configs.planning_of(run, PLANNERS['as_published_ahead24'][2], 'paper', dataset)
    assert (alone.planner.execute, alone.planner.track_ahead) == ('inverse', 24)
    assert alone.planner.endpoint == 'chain'  # Alg. 2's own scoring, not the `cpu` preset's jump
    far = configs.planning_of(run, PLANNERS['model_out_reach124'][2], None, dataset)
    assert (far.routing.reach, far.routing.line_of_sight, far.planner.execute) == (124, False, 'inverse')
    assert PLANNERS['model_out_reach124'][1] == 'router' and far.routing.waypoints == 1024  # the run's routing
    smoothed = configs.planning_of(run, PLANNERS['routed_smoothed16'][2], None, dataset).planner
    assert (smoothed.execute, smoothed.action_window, smoothed.action_gain) == ('actions', 16, 3.0)  # the model's own
    slack = configs.planning_of(run, PLANNERS['routed_inverse_ahead8_goal_slack'][2], None, dataset)
    assert (slack.routing.goal_slack, slack.routing.line_of_sight, slack.planner.track_ahead) == (1.5, True, 8)
    assert run.routing.goal_slack == 0.0  # off in the committed config until its rows are re-measured with it


def test_the_sight_margin_is_the_giant_and_teleport_ants_and_its_row_turns_it_off():
    for dataset, margin in (
        ('antmaze-giant-navigate-v0', 0.5),
        ('antmaze-teleport-stitch-v0', 0.5),
        ('antmaze-medium-navigate-v0', 0.0),
        ('pointmaze-giant-navigate-v0', 0.0),
    ):
        routed = configs.planning_of(configs.load('paper'), PLANNERS['routed'][2], 'cpu', dataset)
        assert routed.routing.sight_margin == margin, dataset  # `--planning cpu`: the cpu config's preset
        off = configs.planning_of(configs.load('cpu', dataset=dataset), PLANNERS['routed_no_margin'][2], None, dataset)
        assert (off.routing.sight_margin, off.routing.line_of_sight) == (0.0, True), dataset
