"""AntMaze planning on tiny data: 29-dim states and 8-dim torques through the planner, the closed loop and the CLI.

The data come from an ant expert after a handful of SAC steps, so the plans are meaningless; what is checked is
the path: shapes, the action the env receives, and that `mcplanner plan` and `mcplanner eval` run on the ant.
"""

import json
import os

import jax
import numpy as np
import pytest

from mcplanner.cli.main import main
from mcplanner.env_reset import seeded_reset
from mcplanner.evaluation.protocol import make_eval_env, protocol_resets
from mcplanner.planners import closed_loop
from mcplanner.planners.decision import decide
from mcplanner.planners.planner import make_planner
from mcplanner.training.components import load_trained

DATASET = 'antmaze-medium-navigate-v0'


class Recording:
    """An env whose step records the action it was given."""

    def __init__(self, env):
        self.env, self.actions, self.action_space = env, [], env.action_space

    def reset(self, **kw):
        return self.env.reset(**kw)

    def step(self, action):
        self.actions.append(np.array(action))
        return self.env.step(action)


def test_a_seeded_reset_repeats_the_ants_goal_observation():
    # The maze's reset settles the ant at the goal with random actions from its action space: seeded from the
    # reset seed, a second run gets the same goal joints and velocities; another seed gives other ones.
    kw = protocol_resets((5,), 1, 0)[0][0]

    def goal(space_seed=None):
        env = make_eval_env(DATASET)
        np.random.seed(0)  # the goal's xy noise (protocol.seed_env_noise)
        if space_seed is None:
            g = seeded_reset(env, **kw)[1]['goal']
        else:
            env.action_space.seed(space_seed)
            g = env.reset(**kw)[1]['goal']
        env.close()
        return g

    first, second, other = goal(), goal(), goal(space_seed=kw['seed'] + 1)
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(other[:2], first[:2])
    assert not np.array_equal(other[2:], first[2:])


def test_mcplanner_plan_gives_the_ant_the_same_goal_at_every_call():
    from mcplanner.cli.plan_cmd import full_states

    def goal():
        env = make_eval_env(DATASET)
        g = full_states(env, np.zeros(2), np.ones(2))[1]
        env.close()
        return g

    first, second = goal(), goal()
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(first[:2], np.ones(2))


def test_ant_plans_have_the_ants_state_and_action_dims(ant_run):
    trained = load_trained(ant_run[1])
    assert (trained.obs_dim, trained.act_dim) == (29, 8)
    env = make_eval_env(DATASET)
    ob, info = env.reset(seed=0, options=dict(task_id=1))
    env.close()
    norm = trained.normalizer
    d = decide(make_planner(trained), norm.norm_obs(ob[None]), norm.norm_obs(info['goal'][None]), jax.random.PRNGKey(0))
    h = trained.config.model.horizon
    assert d.dense.states.shape == (1, h, 29) and d.dense.actions.shape == (1, h, 8)
    assert d.subgoal.shape == (1, 29)


def test_the_ant_executes_the_plans_torques_after_gain_and_clip(ant_run, monkeypatch):
    trained = load_trained(ant_run[1])
    planner = make_planner(trained)
    decisions = []

    def recorded(*args, **kw):
        decisions.append(decide(*args, **kw))
        return decisions[-1]

    monkeypatch.setattr(closed_loop, 'decide', recorded)
    env = Recording(make_eval_env(DATASET))
    reset = [dict(seed=0, options=dict(task_id=1))]
    closed_loop.run_episodes([env], reset, planner, trained.normalizer, jax.random.PRNGKey(0), 3, False)
    env.env.close()
    planned = np.asarray(trained.normalizer.denorm_act(np.asarray(decisions[0].dense.actions[0, :3])))
    expected = np.clip(planner.config.action_gain * planned, -1.0, 1.0)  # planners/closed_loop.py
    assert len(decisions) == 1 and len(env.actions) == 3
    np.testing.assert_allclose(np.stack(env.actions), expected, rtol=1e-6)


@pytest.mark.slow
def test_ant_cli_plans_one_query_and_evaluates_one_episode(ant_run, tmp_path, capsys):
    data, run = ant_run
    picture = str(tmp_path / 'plan.png')
    assert main(['plan', DATASET, '--checkpoint', run, '--task', '1', '--out', picture]) == 0
    assert 'decision latency' in capsys.readouterr().out and os.path.exists(picture)
    out = str(tmp_path / 'eval')
    args = ['eval', DATASET, '--checkpoint', run, '--episodes', '1', '--tasks', '1', '--out', out, '--no-progress']
    assert main(args) == 0
    with open(os.path.join(out, 'results.json')) as f:
        r = json.load(f)
    assert r['runs'][0]['episodes'] == 1 and r['paper_mcplanner'] == 72
    assert len(r['runs'][0]['episode_length']) == 1 and r['runs'][0]['planner_calls'] > 0
    for name in ('task1.png', 'task1_episodes.png'):  # the ant's executed xy path over the maze
        assert os.path.exists(os.path.join(out, 'plots', name)), name


def test_the_datasets_record_names_the_expert_checkpoint_that_collected_it(ant_run, tmp_path):
    data, _ = ant_run
    args = ['data', 'info', DATASET, '--dataset-dir', data, '--results-dir', str(tmp_path)]
    assert main(args) == 0
    with open(tmp_path / f'data_{DATASET}.json') as f:
        record = json.load(f)
    assert record['expert'] == {'agent': 'ant', 'env': 'online-ant-xy-v0', 'step': 32}
    assert record['episodes'] == 2 and record['seed'] == 0
