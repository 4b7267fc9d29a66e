"""Manipulation (no maze): the maze-only settings are off, nothing reads a state's first two dims as xy, the object
read-out of OGBench's state layout, and training, evaluation and pictures through the CLI on tiny cube data."""

import json
import os

import numpy as np
import pytest

from mcplanner import configs
from mcplanner.cli.main import main
from mcplanner.data import jumps, objects
from mcplanner.errors import UserError
from mcplanner.gctm import model as gctm_model
from mcplanner.networks import critic
from mcplanner.planners.routing import hazards, sight, step_scale

DATASET = 'cube-single-play-v0'


def test_maze_only_settings_are_off_without_a_maze_and_kept_in_one():
    cube = configs.load('cpu', dataset=DATASET)
    assert {k: configs._value(cube, k) for k in configs.MAZE_ONLY} == configs.MAZE_ONLY
    maze = configs.load('cpu', dataset='pointmaze-medium-navigate-v0')
    assert maze.train.split_at_jumps and maze.routing.line_of_sight and maze.routing.avoid_jumps
    assert cube.routing.waypoints == maze.routing.waypoints == 1024  # the critic's graph needs no maze


def test_a_maze_only_setting_turned_on_without_a_maze_names_the_fix():
    with pytest.raises(UserError, match=r'--set routing.line_of_sight=false') as e:
        configs.load('cpu', {'routing.line_of_sight': 'true'}, dataset=DATASET)
    assert DATASET in str(e.value)
    with pytest.raises(UserError, match=r'--set model.position_freqs=0'):
        configs.check_dataset(configs.load('cpu', {'model.position_freqs': '4'}), 'puzzle-3x3-play-v0')
    configs.check_dataset(configs.load('cpu', {'model.position_freqs': '4'}), 'antmaze-medium-navigate-v0')


def test_state_layouts_match_ogbench_dims():
    dims = {name: objects.state_dim(f'{name}-v0') for name in ('cube-single', 'cube-double', 'scene', 'puzzle-3x3')}
    assert dims == {'cube-single': 28, 'cube-double': 37, 'scene': 40, 'puzzle-3x3': 55}
    assert objects.state_dim('puzzle-4x4-v0') == 19 + 16 * 4
    with pytest.raises(ValueError, match='not a manipspace env'):
        objects.layout('pointmaze-medium-v0')


def test_object_errors_are_metres_and_wrong_buttons():
    goal = np.zeros(37)
    states = np.zeros((2, 37))
    states[1, 19 + 9 : 19 + 12] = [3.0, 4.0, 0.0]  # cube 2 at 0.5 m (x 10 scaled) in the second state
    errors = objects.object_errors('cube-double-v0', states, goal)
    np.testing.assert_allclose(errors['cube 1'], [0.0, 0.0])
    np.testing.assert_allclose(errors['cube 2'], [0.0, 0.5])

    scene_goal, scene = np.zeros(40), np.zeros((1, 40))
    scene_goal[[28 + 1, 32 + 0]] = 1.0  # goal: button 1 on (one-hot slot 1), button 2 off (slot 0)
    scene[0, [28 + 0, 32 + 0]] = 1.0  # state: both off
    scene[0, 36], scene[0, 38] = 0.9, -1.5  # drawer x 18, window x 15
    e = objects.object_errors('scene-v0', scene, scene_goal)
    assert e['buttons'].tolist() == [1.0]
    np.testing.assert_allclose([e['drawer'][0], e['window'][0]], [0.05, 0.1])
    with pytest.raises(ValueError, match='40 dims'):
        objects.object_errors('scene-v0', np.zeros((1, 28)), np.zeros(28))


def test_an_episode_moved_an_object_where_its_distance_to_the_goal_changed():
    errors = {'cube 1': np.array([0.2, 0.2, 0.195, 0.2]), 'cube 2': np.array([0.3, 0.25, 0.1, 0.12])}
    errors['buttons'] = np.array([3.0, 3.0, 2.0, 3.0])
    assert objects.episode_progress(errors) == {
        'cube 1': (False, 0.195),  # 5 mm of jitter is not a move
        'cube 2': (True, 0.1),
        'buttons': (True, 2.0),  # one button changed, even if it changed back
    }


def test_step_pairs_move_over_all_dims_without_a_maze():
    a = np.zeros((4, 3), np.float32)
    b = np.array([[0, 0, 5], [0, 0, 0.1], [1, 0, 0], [0, 0, 4]], np.float32)
    k = np.ones(4, np.int32)
    kept_xy = step_scale.moving((a, b, k), share=0.5, quantile=1.0)[1]
    kept_all = step_scale.moving((a, b, k), share=0.5, quantile=1.0, dims=None)[1]
    np.testing.assert_array_equal(kept_xy, b[[2]])  # by xy only the third pair moved
    # Over all dims, each in units of its std over the pairs (dim 0: 0.331, dim 2: 1.958), the moves are 2.55,
    # 0.05, 3.02 and 2.04; at least half of the largest: all but the second.
    np.testing.assert_array_equal(kept_all, b[[0, 2, 3]])


def _refuse_xy(*args, **kwargs):
    raise AssertionError('a maze-only xy reader was called on a dataset without a maze')


@pytest.mark.slow
def test_cube_trains_evaluates_and_draws_without_reading_xy(tmp_path, monkeypatch, capsys):
    from mcplanner.data.make import make_dataset

    xy_readers = [(jumps, 'rows'), (sight, 'grid'), (sight, 'make'), (hazards, 'of'), (hazards, 'discs')]
    xy_readers += [(gctm_model, 'position_features'), (critic, 'position_features')]
    for module, name in xy_readers:
        monkeypatch.setattr(module, name, _refuse_xy)
    data = str(tmp_path / 'data')
    make_dataset(DATASET, data, episodes=2, seed=0, show_progress=False)
    monkeypatch.setenv('OGBENCH_DATA_DIR', data)
    run = str(tmp_path / 'run')
    tiny_routed = ['--set', 'routing.waypoints=32', '--set', 'routing.edge=8', '--set', 'routing.calibrate_steps=true']
    assert main(['train', DATASET, '--config', 'tiny', '--workdir', run, '--no-progress', *tiny_routed]) == 0
    saved = json.load(open(os.path.join(run, 'config.json')))
    assert saved['train']['split_at_jumps'] is False and saved['routing']['line_of_sight'] is False
    out = str(tmp_path / 'eval')
    args = ['eval', DATASET, '--checkpoint', run, '--episodes', '1', '--tasks', '1', '--out', out, '--no-progress']
    assert main(args) == 0
    result = json.load(open(os.path.join(out, 'results.json')))
    assert result['runs'][0]['episode_length'][0] <= 200  # cube-single's evaluation time limit
    assert os.path.getsize(os.path.join(out, 'plots', 'task1_objects.png')) > 0
    assert os.path.getsize(os.path.join(out, 'plots', 'task1_frames.png')) > 0  # rendered offscreen (EGL)
    cube = result['runs'][0]['object_progress']['task1']['cube 1']
    assert cube['moved'] in (0.0, 1.0) and 0 < cube['closest_mean'] < 1  # one episode; metres on a ~0.6 m table
    assert main([*args[:-1], '--set', 'routing.avoid_jumps=true']) == 2
    assert 'routing.avoid_jumps' in capsys.readouterr().err


def test_replayed_actions_pass_through_the_evaluated_states():
    from mcplanner.evaluation import frames
    from mcplanner.evaluation.protocol import protocol_episodes

    envs, resets, _ = protocol_episodes(DATASET, (2,), 1, seed=3)
    env, reset = envs[0], resets[0]
    ob, _ = env.reset(**reset)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (25, env.action_space.shape[0])).astype(np.float32)
    for a in actions:
        ob, *_ = env.step(a)
    env.close()
    steps, images, goal, last = frames.replay(DATASET, reset, actions, count=4, size=48)
    assert steps == [0, 8, 17, 25] and images.shape == (4, 48, 48, 3) and goal.shape == (48, 48, 3)
    np.testing.assert_array_equal(last, ob)
    assert frames.frame_steps(3, 6) == [0, 1, 2, 3]
