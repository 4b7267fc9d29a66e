"""MCPlanner executed through an inverse-dynamics model (planner.execute 'inverse'): the phase trained for an
existing run, the planner that keeps it only when asked, the executed actions, and the CLI run."""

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
from mcplanner.planners import closed_loop
from mcplanner.planners.decision import Decision
from mcplanner.planners.mcplanner import Plan
from mcplanner.planners.planner import make_planner
from mcplanner.training.components import load_trained
from test_closed_loop_and_eval import ScriptedEnv


def _inverse(trained):
    return configs.planning_of(trained.config, {'planner.execute': 'inverse'})


def _ramp_decide(h):
    """A decide stand-in whose dense plan's states (normalized) are keyframe j -> (j, -j) / h."""

    def fake(planner, obs, goal, rng, **kw):
        b = obs.shape[0]
        j = jnp.arange(h, dtype=jnp.float32) / h
        states = jnp.broadcast_to(jnp.stack([j, -j], -1), (b, h, 2))
        z = jnp.zeros(b)
        p = Plan(states, jnp.ones((b, h, 2)), jnp.zeros((b, 5, h, 2)), z, z, z, z[:, None], z[:, None, None])
        return Decision(p, p, jnp.ones(b, jnp.int32), goal, goal, z, jnp.ones(b, bool), jnp.zeros(b, bool))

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
