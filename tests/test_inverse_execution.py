"""MCPlanner executed through an inverse-dynamics model (planner.execute 'inverse'): the phase trained for an
existing run, the planner that keeps it only when asked, the executed actions, and the CLI run."""

import dataclasses
import json
import os
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mcplanner import configs
from mcplanner.cli.main import main
from mcplanner.errors import UserError
from mcplanner.methods import inverse_dynamics
from mcplanner.planners import closed_loop
from mcplanner.planners.decision import Decision
from mcplanner.planners.mcplanner import Plan
from mcplanner.planners.planner import make_planner
from mcplanner.training.components import load_trained
from test_closed_loop_and_eval import ScriptedEnv

INVERSE = {'planner.execute': 'inverse'}


def _inverse(trained):
    return configs.planning_of(trained.config, INVERSE)


def _ramp_decide(h, route_target=None):
    """A decide stand-in whose dense plan's states (normalized) are keyframe j -> (j, -j) / h, whose subgoal is
    the goal, and whose routing target is `route_target` [obs] (normalized; default: the goal too)."""

    def fake(planner, obs, goal, rng, **kw):
        b = obs.shape[0]
        j = jnp.arange(h, dtype=jnp.float32) / h
        states = jnp.broadcast_to(jnp.stack([j, -j], -1), (b, h, 2))
        z = jnp.zeros(b)
        p = Plan(states, jnp.ones((b, h, 2)), jnp.zeros((b, 5, h, 2)), z, z, z, z[:, None], z[:, None, None])
        target = goal if route_target is None else jnp.broadcast_to(route_target, goal.shape)
        return Decision(p, p, jnp.ones(b, jnp.int32), goal, target, z, jnp.ones(b, bool), jnp.zeros(b, bool))

    return fake


def test_a_run_without_an_inverse_model_says_how_to_train_one(tiny_run):
    trained = load_trained(tiny_run)
    assert make_planner(trained).model.inverse_net is None
    with pytest.raises(UserError, match='--inverse-only'):
        make_planner(trained, _inverse(trained))


@pytest.mark.slow
def test_an_mcplanner_run_trains_an_inverse_model_and_executes_it(tiny_run, tmp_path, data_dir, monkeypatch):
    monkeypatch.setenv('OGBENCH_DATA_DIR', data_dir)
    workdir = str(tmp_path / 'run')
    shutil.copytree(tiny_run, workdir)
    train = ['train', 'pointmaze-medium-navigate-v0', '--config', 'tiny', '--workdir', workdir, '--inverse-only']
    assert main([*train, '--no-progress']) == 0
    assert os.path.isdir(os.path.join(workdir, 'inverse'))
    trained = load_trained(workdir)
    assert make_planner(trained).model.inverse_net is None  # the run's own planner still executes its actions
    planner = make_planner(trained, _inverse(trained))
    assert planner.model.inverse_net is not None and planner.model.method == 'mcplanner'

    # Each step executes f(observed state, the plan's next keyframe, gap 1), not the plan's actions (all ones).
    h = trained.config.model.horizon
    monkeypatch.setattr(closed_loop, 'decide', _ramp_decide(h))
    env = ScriptedEnv(None, 3)
    closed_loop.run_episodes([env], [{}], planner, trained.normalizer, jax.random.PRNGKey(0), 3, False)
    norm = trained.normalizer
    obs = jnp.asarray(norm.norm_obs(np.zeros((3, 2), np.float32)))
    nxt = jnp.stack([jnp.arange(1, 4) / h, -jnp.arange(1, 4) / h], -1).astype(jnp.float32)
    inv = planner.model.inverse_net.apply(planner.inverse_params, obs, nxt, jnp.ones(3, jnp.int32))
    want = norm.denorm_act(np.asarray(inv))
    np.testing.assert_allclose(np.stack(env.actions), np.clip(want, -1, 1), rtol=1e-5, atol=1e-6)
    monkeypatch.undo()

    monkeypatch.setenv('OGBENCH_DATA_DIR', data_dir)
    evaluate = ['eval', 'pointmaze-medium-navigate-v0', '--checkpoint', workdir, '--episodes', '1', '--tasks', '1']
    assert main([*evaluate, '--set', 'planner.execute=inverse', '--no-progress']) == 0
    results = json.load(open(os.path.join(workdir, 'eval', 'results.json')))
    assert results['planner']['execute'] == 'inverse' and 'task1' in results['per_task_success']


def test_an_xy_target_inverse_model_sees_only_the_targets_xy_offset():
    ic = configs.InverseConfig(max_gap=16, xy_target=True)
    state = inverse_dynamics.create(jax.random.PRNGKey(0), 5, 3, ic)
    obs = jax.random.normal(jax.random.PRNGKey(1), (4, 5))
    target = jax.random.normal(jax.random.PRNGKey(2), (4, 5))
    gap = jnp.full(4, 8, jnp.int32)
    out = state.net.apply(state.params, obs, target, gap)
    other_joints = target.at[:, 2:].set(7.0)  # the target's non-xy dimensions are not read
    np.testing.assert_array_equal(state.net.apply(state.params, obs, other_joints, gap), out)
    # Its first layer's inputs: obs (5), the xy offset (2), the gap (1).
    assert state.params['params']['Dense_0']['kernel'].shape == (5 + 2 + 1, 256)
    assert out.shape == (4, 3) and configs.MAZE_ONLY['inverse.xy_target'] is False


@pytest.mark.parametrize('controller', ['target', 'router'])
def test_the_model_out_controllers_drive_the_inverse_model_toward_their_target(tiny_run, monkeypatch, controller):
    trained = load_trained(tiny_run)
    inv = inverse_dynamics.create(jax.random.PRNGKey(3), 2, 2, configs.InverseConfig(max_gap=8))
    trained = dataclasses.replace(trained, inverse_net=inv.net, inverse_params=inv.params)
    planner = make_planner(trained, configs.planning_of(trained.config, INVERSE | {'planner.track_ahead': 4}))
    route = jnp.float32([0.5, -0.25])  # the routing layer's target (normalized), not the subgoal
    monkeypatch.setattr(closed_loop, 'decide', _ramp_decide(trained.config.model.horizon, route))
    env = ScriptedEnv(None, 3)
    closed_loop.run_episodes([env], [{}], planner, trained.normalizer, jax.random.PRNGKey(0), 3, False, controller)
    # Every step: f(s_t, the decision's subgoal (the env's goal, ones) or the routing target, gap track_ahead);
    # the ramp plan is unused.
    norm = trained.normalizer
    obs = jnp.asarray(norm.norm_obs(np.zeros((3, 2), np.float32)))
    goal = jnp.asarray(norm.norm_obs(np.ones((3, 2), np.float32)))
    act = lambda aim: norm.denorm_act(np.asarray(inv.net.apply(inv.params, obs, aim, jnp.full(3, 4, jnp.int32))))  # noqa: E731
    aims = {'target': goal, 'router': jnp.broadcast_to(route, (3, 2))}
    want, other = act(aims[controller]), act(aims['router' if controller == 'target' else 'target'])
    assert not np.allclose(np.clip(want, -1, 1), np.clip(other, -1, 1), atol=1e-3)  # the two aims are told apart
    np.testing.assert_allclose(np.stack(env.actions), np.clip(want, -1, 1), rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="planner.execute 'inverse'"):
        closed_loop.run_episodes(
            [env], [{}], make_planner(trained), trained.normalizer, jax.random.PRNGKey(0), 3, False, controller
        )


def test_an_inverse_phase_refuses_a_kept_model_that_computes_another_function(tmp_path):
    from mcplanner.data.normalizer import Normalizer
    from mcplanner.training.inverse_loop import load_inverse, train_inverse

    rng = np.random.default_rng(0)
    obs, act = rng.normal(size=(200, 3)).astype(np.float32), rng.normal(size=(200, 2)).astype(np.float32)
    terminals = np.zeros(200, bool)
    terminals[99::100] = True
    norm = Normalizer.fit(obs, act)
    config = configs.load('tiny', {'inverse.max_gap': '4'})
    args = (obs, act, terminals, norm, str(tmp_path))
    assert train_inverse(config, *args, show_progress=False)['inverse_steps'] == 20
    assert train_inverse(config, *args, show_progress=False)['inverse_minutes_this_call'] == 0.0  # finished: kept
    with pytest.raises(UserError, match=r'max_gap 4; the config asks for inverse.max_gap=8\. Delete'):
        train_inverse(configs.load('tiny', {'inverse.max_gap': '8'}), *args, show_progress=False)
    longer = configs.load('tiny', {'inverse.max_gap': '4', 'inverse.steps': '30'})
    assert train_inverse(longer, *args, show_progress=False)['inverse_steps'] == 30  # more steps: resumed
    assert load_inverse(str(tmp_path))[0].max_gap == 4
