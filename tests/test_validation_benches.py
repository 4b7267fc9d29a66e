"""The validation benches: the plans they compare (bench/common.validation_plans), bench/consistency_drift.py's
rows along the ODE, bench/plan_validity.py's maze measures and bench/object_validity.py's cube measures, exactly, on
plans whose answers are known."""

import os
import sys

import numpy as np

from mcplanner.data import objects
from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.training.components import load_trained

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'bench'))
from common import validation_plans, validation_queries, validation_windows  # noqa: E402
from consistency_drift import drift_rows, ode_path  # noqa: E402
from object_validity import cube_validity  # noqa: E402
from plan_validity import validity_rows  # noqa: E402

CUBE = slice(19, 22)


def _plan(cube_m, effector_m):
    """[H, 28] cube-single states with the cube's and the effector's xyz given in metres (stored x 10)."""
    s = np.zeros((len(cube_m), 28))
    s[:, CUBE], s[:, objects.EFFECTOR] = 10 * np.asarray(cube_m), 10 * np.asarray(effector_m)
    return s


def test_positions_are_read_in_metres():
    s = _plan([[0.1, -0.2, 0.02]], [[0.0, 0.3, 0.25]])
    np.testing.assert_allclose(objects.cube_xyz('cube-single-v0', s), [[[0.1, -0.2, 0.02]]])
    np.testing.assert_allclose(objects.effector_xyz(s), [[0.0, 0.3, 0.25]])
    assert objects.cube_xyz('cube-double-v0', np.zeros((5, 37))).shape == (5, 2, 3)


def test_a_carried_cube_is_valid_and_a_sliding_one_is_not():
    path = np.linspace(0, 0.2, 4)[:, None] * [1, 0, 0] + [0, 0, 0.02]  # 4 keyframes, 6.7 cm apart
    carried = _plan(path, path + [0, 0, 0.01])  # the effector 1 cm above the cube throughout
    sliding = _plan(path, np.tile([0, 0.3, 0.3], (4, 1)))  # the effector ~40 cm away
    sunk = _plan(np.tile([0, 0, 0.005], (4, 1)), np.tile([0, 0.3, 0.3], (4, 1)))  # resting half in the table
    states = np.stack([carried, sliding, sunk])
    start = goal = _plan([[0, 0, 0.02]], [[0, 0, 0.03]])[0]
    m = cube_validity('cube-single-v0', states, np.stack([start] * 3), np.stack([goal] * 3))
    assert m['unheld_moves'] == 1 / 3  # the sliding plan's 3 pairs of 9; carried and sunk cubes do not slide
    assert m['in_table'] == 4 / 12  # the sunk plan's 4 keyframes
    np.testing.assert_allclose(m['start_error_m'], 0.015 / 3)  # only the sunk cube starts off (1.5 cm down)
    np.testing.assert_allclose(m['end_error_m'], (0.2 + 0.2 + 0.015) / 3)
    # the carried plan's effector starts where the start's is (3 cm up); the other two ~40 cm from it
    np.testing.assert_allclose(m['effector_start_error_m'], 2 * np.linalg.norm([0, 0.3, 0.27]) / 3)


def test_every_source_at_every_stride_in_raw_units(tiny_run):
    tm = load_trained(tiny_run)
    rows = list(validation_plans(tm, None, 3))
    sources = ['data', 'prior', 'G(x1,1,0)', 'two-step chain', 'FM Euler 20']
    assert [(r[0], r[2]) for r in rows] == [(k, n) for k in validation_windows(tm).strides for n in sources]
    h = tm.config.model.horizon
    for stride, batch, name, states, actions in rows:
        assert states.shape == (3, h, tm.obs_dim) and actions.shape == (3, h, tm.act_dim)
        assert (batch.stride == stride).all()
        if name == 'data':  # the windows themselves, back in raw units
            np.testing.assert_allclose(states, tm.normalizer.denorm_obs(batch.states), rtol=1e-6)
            np.testing.assert_allclose(actions, tm.normalizer.denorm_act(batch.actions), rtol=1e-6)


def test_first_action_scores_against_the_data_mean():
    from first_action import scored

    data = np.zeros((2, 8, 1))
    data[0], data[1] = 1.0, -1.0  # mean action 0: its MSE is 1 at every step
    half = data * 0.5  # halfway to the data: MSE 0.25
    rows = scored({'data': data, 'half': half, 'opposite': -data}, data)
    assert rows['data mean'] == {'mse_step0': 1.0, 'mse_first_8': 1.0, 'explained_step0': 0.0, 'explained_first_8': 0.0}
    assert rows['data']['explained_step0'] == 1.0 and rows['data']['mse_first_8'] == 0.0
    assert rows['half']['mse_step0'] == 0.25 and rows['half']['explained_first_8'] == 0.75
    assert rows['opposite']['explained_step0'] == -3.0  # MSE 4: worse than ignoring the state


def test_first_action_asks_the_inverse_model_for_the_data_state_ahead(tiny_run):
    """The inverse model is queried from each of the first 8 states toward the state `ahead` steps on, the gap
    cut at the window's last state."""
    import dataclasses

    import jax.numpy as jnp

    from first_action import compare, inverse_actions

    tm = load_trained(tiny_run)

    class GapNet:  # returns the gap it was asked for, in every action dimension
        def apply(self, params, obs, target, gap):
            return jnp.tile(gap[:, None].astype(jnp.float32), (1, tm.act_dim))

    tm = dataclasses.replace(tm, inverse_net=GapNet(), inverse_params={})
    h = tm.config.model.horizon
    states = np.zeros((2, h, tm.obs_dim), np.float32)
    out = inverse_actions(tm, states, 3)
    gaps = np.minimum(np.arange(8) + 3, h - 1) - np.arange(8)
    np.testing.assert_allclose(tm.normalizer.norm_act(out)[0, :, 0], gaps, rtol=1e-5)
    rows = compare(tm, None, 3, 1)
    assert list(rows) == ['data mean', 'G(x1,1,0)', 'two-step chain', 'FM Euler 20', 'inverse model, 1 ahead']


def test_plan_validity_counts_keyframes_in_walls_and_action_norms():
    # free cells (1, 1), (1, 2), (2, 2) of a 4 x 4 map: xy (0, 0) and (4, 0) are free, (-4, 0) and (0, 4) walls
    walls = np.array([[1, 1, 1, 1], [1, 0, 0, 1], [1, 1, 0, 1], [1, 1, 1, 1]])
    geo = MazeGeometry(walls, maze_unit=4.0, offset=(4.0, 4.0))
    h = 10
    free = np.tile([[0.0, 0.0]], (h, 1))
    through_wall = free.copy()
    through_wall[3:5] = [-4.0, 0.0]  # 2 of 10 keyframes
    states = np.stack([free, through_wall])
    acts = np.zeros((2, h, 2))
    acts[0, :, 0] = 1.0  # norm 1 at every keyframe, all in one direction
    acts[1, :, 0] = np.where(np.arange(h) % 2 == 0, 0.5, -0.5)  # norm 0.5, zig-zag: its first 8 average to 0
    rows = validity_rows([(1, None, 'G', states, acts), (4, None, 'G', states[:1], acts[:1])], geo)
    assert rows[1]['G']['keyframes_in_walls'] == 2 / 20
    assert rows[1]['G']['plans_touching_walls'] == 1 / 2
    assert rows[1]['G']['mean_action_norm'] == 0.75
    assert rows[1]['G']['net_action_norm_first_8'] == 0.5  # (1 + 0) / 2
    assert rows[4]['G'] == {'keyframes_in_walls': 0.0, 'plans_touching_walls': 0.0, 'mean_action_norm': 1.0}


def test_drift_rows_follow_the_ode_path_to_its_endpoint(tiny_run):
    import jax.numpy as jnp

    tm = load_trained(tiny_run)
    windows = validation_windows(tm)
    _, x1, cond = validation_queries(tm, windows, windows.strides[0], 3)
    grid = [1.0, 0.5, 0.1, 0.0]
    path = ode_path(tm, x1, cond, grid)
    assert path.shape == (4, *x1.shape)
    np.testing.assert_array_equal(path[0], x1)  # the path starts at the prior draw
    rows, ode_norm = drift_rows(tm, x1, cond, grid)
    assert [r['t'] for r in rows] == grid
    last = rows[-1]  # at t = 0 the "jump" is the ODE's endpoint itself
    assert last['rms_to_ode'] == 0.0 and last['rms_actions'] == 0.0
    assert last['jump_action_norm'] == last['denoiser_action_norm'] == ode_norm
    od = tm.obs_dim
    expected = np.linalg.norm(tm.normalizer.denorm_act(np.asarray(path[-1][..., od:])), axis=-1).mean()
    np.testing.assert_allclose(ode_norm, expected, rtol=1e-6)
    jump = tm.gctm.G(tm.params, x1, jnp.ones(3), jnp.zeros(3), cond)
    np.testing.assert_allclose(rows[0]['rms_to_ode'], float(jnp.sqrt(jnp.mean((jump - path[-1]) ** 2))), rtol=1e-5)
