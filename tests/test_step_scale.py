"""The critic's steps calibrated to real steps: the stored step pairs, the fitted map, and its use by the choice."""

import dataclasses
import os

import jax.numpy as jnp
import numpy as np
import pytest

from mcplanner.errors import UserError
from mcplanner.planners.planner import PlannerModel
from mcplanner.planners.routing import Routing, step_scale
from mcplanner.planners.routing import target as choice
from mcplanner.planners.routing.run_files import RunFiles
from mcplanner.training.components import load_trained

GAMMA = 0.99


@dataclasses.dataclass(frozen=True)
class StillGCTM:
    def G(self, params, x, t, s, cond):
        return x


@dataclasses.dataclass(frozen=True)
class LinearCritic:
    """steps_to_goal(V(s, g)) = 10 ||s - g|| exactly."""

    def apply(self, params, s, g):
        d = 10.0 * jnp.linalg.norm(s - g, axis=-1)
        return -(1.0 - GAMMA**d) / (1.0 - GAMMA)


@dataclasses.dataclass(frozen=True)
class SquareCritic:
    """An optimistic-then-pessimistic critic: steps_to_goal(V(s, g)) = ||s - g||^2 exactly."""

    def apply(self, params, s, g):
        d = jnp.sum((s - g) ** 2, axis=-1)
        return -(1.0 - GAMMA**d) / (1.0 - GAMMA)


PM = PlannerModel(gctm=StillGCTM(), critic_net=LinearCritic(), obs_dim=2, act_dim=1, horizon=8, discount=GAMMA)
SQ = PlannerModel(gctm=StillGCTM(), critic_net=SquareCritic(), obs_dim=1, act_dim=1, horizon=8, discount=GAMMA)


def test_pairs_are_k_steps_apart_inside_one_episode():
    obs = np.repeat(np.arange(100, dtype=np.float32)[:, None], 2, axis=1)  # row i holds (i, i)
    terminals = (np.arange(100) % 10 == 9).astype(np.float32)  # ten episodes of ten steps
    a, b, k = step_scale.draw_pairs(obs, terminals, offsets=(1, 4, 16), per_offset=50, seed=0)
    np.testing.assert_array_equal(b[:, 0] - a[:, 0], k)
    np.testing.assert_array_equal(a[:, 0] // 10, b[:, 0] // 10)  # never across an episode's end
    assert set(np.unique(k)) == {1, 4}  # 16 steps fit in no ten-step episode
    with pytest.raises(UserError, match='longer episodes'):
        step_scale.draw_pairs(obs, terminals, offsets=(16,))


def test_moving_drops_the_pairs_where_the_expert_hovers():
    k = np.repeat(np.array([4, 16], np.int32), 4)
    a = np.zeros((8, 2), np.float32)
    moved = np.array([0.1, 2.0, 3.0, 4.0, 0.5, 6.0, 7.0, 8.0], np.float32)  # per offset: one hovering pair
    b = np.stack([moved, np.zeros(8, np.float32)], axis=1)
    a2, b2, k2 = step_scale.moving((a, b, k), share=0.5, quantile=1.0)  # keep >= half of each offset's largest
    np.testing.assert_array_equal(b2[:, 0], [2.0, 3.0, 4.0, 6.0, 7.0, 8.0])
    np.testing.assert_array_equal(k2, [4, 4, 4, 16, 16, 16])
    assert a2.shape == (6, 2)


def test_fit_puts_each_offsets_median_on_its_offset_and_apply_interpolates():
    k = np.repeat(np.array([1, 2, 4, 8], np.int32), 3)
    a = np.zeros((len(k), 1), np.float32)
    b = k[:, None].astype(np.float32)  # the critic says k^2 steps for a pair k apart
    xp, fp = step_scale.fit(SQ, None, (a, b, k))
    np.testing.assert_allclose(xp, [1, 4, 16, 64], rtol=1e-3)
    np.testing.assert_allclose(fp, [1, 2, 4, 8])
    got = step_scale.apply(jnp.array([0.25, 4.0, 9.0, 100.0]), (xp, fp))
    # below the first knot: 1; a knot: its offset; between 4 and 16: linear; beyond 64: one to one after 8.
    np.testing.assert_allclose(got, [1.0, 2.0, 2.0 + 5.0 / 12.0 * 2.0, 8.0 + 36.0], rtol=1e-3)
    assert step_scale.apply(jnp.array([3.0]), None)[0] == 3.0


def test_reach_is_in_real_steps_once_calibrated():
    points = jnp.array([[1.0, 0.0], [2.0, 0.0]])  # the critic: 10 and 20 steps from the origin
    goal, obs = jnp.array([[6.0, 0.0]]), jnp.zeros((1, 2))
    target, dist, _ = choice.choose(PM, None, obs, goal, Routing(waypoints=points), 30.0, 0.0)
    np.testing.assert_allclose(target[0], [2.0, 0.0], atol=1e-6)
    double = (jnp.array([0.0, 100.0]), jnp.array([0.0, 200.0]))  # real steps = twice the critic's
    target, dist, _ = choice.choose(PM, None, obs, goal, Routing(waypoints=points, knots=double), 30.0, 0.0)
    np.testing.assert_allclose(target[0], [1.0, 0.0], atol=1e-6)  # [2, 0] is now 40 real steps away
    np.testing.assert_allclose(dist[0], 20.0, rtol=1e-3)


def test_run_files_keep_the_step_pairs_drawn_from_the_training_file(tiny_run, data_dir):
    from mcplanner.data import files

    a, b, k = RunFiles(load_trained(tiny_run)).step_pairs()
    assert a.shape == b.shape and a.shape[0] == k.shape[0] > 0
    assert set(np.unique(k)) <= set(step_scale.OFFSETS)
    train, _ = files.load_pair('pointmaze-medium-navigate-v0', data_dir)
    expect = step_scale.draw_pairs(train['observations'], train['terminals'], seed=0)
    np.testing.assert_array_equal(a, expect[0]) and np.testing.assert_array_equal(k, expect[2])
    assert os.path.exists(os.path.join(tiny_run, 'routing', 'step_pairs.npz'))
