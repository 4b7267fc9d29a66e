"""MCPlanner-2 (planner.coarse_run): a second run's GCTM plans the coarse level, this run's the dense level."""

import dataclasses
import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mcplanner import configs
from mcplanner.cli.main import main
from mcplanner.errors import UserError
from mcplanner.planners.decision import decide
from mcplanner.planners.mcplanner import plan
from mcplanner.planners.planner import _check_same_space, make_planner
from mcplanner.training.components import load_coarse_run, load_trained
from mcplanner.training.loop import train

DATASET = 'pointmaze-medium-navigate-v0'


@pytest.fixture(scope='module')
def coarse_run(tmp_path_factory, data_dir):
    """A tiny high-level run: stride 4 only, another seed (so its weights differ from tiny_run's)."""
    workdir = str(tmp_path_factory.mktemp('coarse_run'))
    config = configs.load('tiny', {'model.strides': '[4]', 'train.seed': '1'}, dataset=DATASET)
    train(config, DATASET, workdir, data_dir, show_progress=False)
    return workdir


@pytest.fixture(scope='module')
def trained(tiny_run):
    return load_trained(tiny_run)


def _two_model_planner(trained, coarse_run):
    config = configs.planning_of(trained.config, {'planner.coarse_run': coarse_run})
    return make_planner(trained, config, load_coarse_run(config))


def test_the_coarse_level_is_the_coarse_runs_plan_and_the_dense_level_this_runs(trained, coarse_run):
    planner = _two_model_planner(trained, coarse_run)
    other = load_trained(coarse_run)
    assert planner.strides == (4,) and planner.coarse_level.strides == (4,)
    for a, b in zip(jax.tree.leaves(planner.coarse_level.params), jax.tree.leaves(other.params), strict=True):
        np.testing.assert_array_equal(a, b)
    rng = np.random.default_rng(0)
    obs = jnp.asarray(rng.normal(size=(3, 2)), jnp.float32)
    goal = obs + 2.0
    key = jax.random.PRNGKey(3)
    d = decide(planner, obs, goal, key, force_stride=4)  # a window of 28 steps > the dense one: coarse is planned
    assert np.asarray(d.coarse_used).all()
    k_coarse, k_dense = jax.random.split(key)
    stride = jnp.full((3,), 4, jnp.int32)
    expected = plan(planner.coarse_level, obs, goal, stride, k_coarse, with_hierarchy=False)
    np.testing.assert_allclose(d.coarse.states, expected.states, atol=1e-5)
    one_model = decide(make_planner(trained), obs, goal, key, force_stride=4)
    assert not np.allclose(d.coarse.states, one_model.coarse.states, atol=1e-3)
    dense = plan(planner, obs, d.subgoal, jnp.ones((3,), jnp.int32), k_dense, with_hierarchy=False)
    np.testing.assert_allclose(d.dense.states, dense.states, atol=1e-5)
    np.testing.assert_allclose(d.dense.actions, dense.actions, atol=1e-5)


def test_a_coarse_run_of_another_space_is_refused_naming_it(trained):
    stitch = dataclasses.replace(trained, dataset='pointmaze-medium-stitch-v0')
    with pytest.raises(UserError, match='planner.coarse_run X is a run of'):
        _check_same_space(trained, stitch, 'X')
    norm = dataclasses.replace(trained.normalizer, obs_std=trained.normalizer.obs_std * 2)
    with pytest.raises(UserError, match='normalizes states differently'):
        _check_same_space(trained, dataclasses.replace(trained, normalizer=norm), 'X')
    _check_same_space(trained, trained, 'X')  # the same run passes


def test_a_coarse_run_without_a_checkpoint_is_refused(trained, tmp_path):
    with pytest.raises(UserError, match='no checkpoint under'):
        _two_model_planner(trained, str(tmp_path))
    named = configs.planning_of(trained.config, {'planner.coarse_run': str(tmp_path)})
    with pytest.raises(ValueError, match='exactly when the config names one'):
        make_planner(trained, named)  # the caller forgot to load it


@pytest.mark.slow
def test_eval_plans_with_two_models_through_the_cli(tiny_run, coarse_run, data_dir, monkeypatch, tmp_path):
    monkeypatch.setenv('OGBENCH_DATA_DIR', data_dir)
    out = str(tmp_path / 'eval')
    args = ['eval', DATASET, '--checkpoint', tiny_run, '--episodes', '1', '--tasks', '1', '--no-progress']
    assert main([*args, '--out', out, '--set', f'planner.coarse_run={coarse_run}']) == 0
    results = json.load(open(os.path.join(out, 'results.json')))
    assert results['planner']['coarse_run'] == coarse_run  # the coarse model's run is named in the results
    assert 'task1' in results['per_task_success']
