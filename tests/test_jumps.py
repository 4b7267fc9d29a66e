"""Jumps in the data (data/jumps.py) and the planner staying out of the gambling ones (routing/hazards.py)."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from kit import make
from mcplanner.configs import PlannerConfig
from mcplanner.data import jumps
from mcplanner.data.normalizer import Normalizer
from mcplanner.planners.mcplanner import plan
from mcplanner.planners.planner import PlannerModel
from mcplanner.planners.routing import Routing, hazards
from mcplanner.planners.routing.run_files import RunFiles
from mcplanner.training.components import load_trained


def walk(start, steps):
    """An episode from `start` moving by each row of `steps` [T, 2]."""
    return np.cumsum(np.concatenate([np.asarray(start, np.float32)[None], steps]), axis=0)


def test_find_keeps_jumps_inside_episodes_only():
    a = walk([0, 0], np.tile([[0.1, 0.0]], (199, 1)))  # 200 rows, steps of 0.1
    a[6:] += [5.0, 0.0]  # a jump of 5.1 between rows 5 and 6
    b = walk([50, 50], np.tile([[0.0, 0.1]], (199, 1)))  # the step from a's end to b's start is not a transition
    obs = np.concatenate([a, b])
    terminals = np.zeros(len(obs), bool)
    terminals[199] = terminals[-1] = True
    origins, landings, step = jumps.find(obs, terminals)
    np.testing.assert_allclose(step, 0.1, atol=1e-4)  # every in-episode step but the jump is 0.1 (99th pct)
    np.testing.assert_allclose(origins, [a[5]], atol=1e-5)
    np.testing.assert_allclose(landings, [a[6]], atol=1e-5)


def test_split_ends_windows_at_jumps():
    from mcplanner.data.sampler import WindowSampler

    obs = walk([0, 0], np.tile([[0.1, 0.0]], (199, 1)))  # one episode of 200 rows, a jump after row 99
    obs[100:] += [5.0, 0.0]
    terminals = np.zeros(len(obs), bool)
    terminals[-1] = True
    cut = jumps.split(obs, terminals)
    assert np.flatnonzero(cut).tolist() == [99, 199] and terminals.sum() == 1  # the input is left as it was
    sampler = WindowSampler(obs, np.zeros((len(obs), 1), np.float32), cut, horizon=8, strides=(1, 4))
    batch = sampler.sample(np.random.default_rng(0), 512)
    raw = sampler.normalizer.denorm_obs(batch.states)
    assert np.abs(np.diff(raw[..., 0], axis=1)).max() < 0.1 * 4 + 1e-4  # no window holds the 5.1 jump
    whole = WindowSampler(obs, np.zeros((len(obs), 1), np.float32), terminals, horizon=8, strides=(1, 4))
    raw = whole.normalizer.denorm_obs(whole.sample(np.random.default_rng(0), 512).states)
    assert np.abs(np.diff(raw[..., 0], axis=1)).max() > 5.0  # without the split, some do


def test_gambles_are_sources_whose_landings_spread():
    step = 0.1
    # Source A near (0, 0): four jumps landing at (10, 0) or (0, 10): a gamble. Source B near (20, 20): always
    # to (30, 30): a deterministic shortcut, no disc.
    origins = np.array([[-0.1, 0.0], [0.1, 0.0], [0.0, 0.1], [0.0, -0.1], [20.0, 20.0], [20.1, 20.0]], np.float32)
    landings = np.array([[10, 0], [0, 10], [10, 0], [0, 10], [30, 30], [30, 30]], np.float32)
    centres, radii = hazards.gambles(origins, landings, step)
    np.testing.assert_allclose(centres, [[0.0, 0.0]], atol=1e-6)
    np.testing.assert_allclose(radii, [0.1], atol=1e-6)
    empty = hazards.gambles(np.zeros((0, 2), np.float32), np.zeros((0, 2), np.float32), step)
    assert empty[0].shape == (0, 2) and empty[1].shape == (0,)


def test_a_maze_without_jumps_has_no_gambles_and_the_file_is_kept(tiny_run):
    run = RunFiles(load_trained(tiny_run))
    centres, radii = run.gambles()  # PointMaze medium has no teleporters
    assert centres.shape == (0, 2) and radii.shape == (0,)
    assert run.gambles()[0].shape == (0, 2)  # read back from RUN/routing/gambles.npz


def test_outside_and_entered_are_exact():
    centres, radii = np.array([[0.0, 0.0]], np.float32), np.array([1.0], np.float32)
    xy = np.array([[1.4, 0.0], [1.6, 0.0], [0.0, 0.0]], np.float32)
    np.testing.assert_array_equal(hazards.outside(xy, centres, radii, margin=0.5), [False, True, False])
    norm = Normalizer(np.full(2, 1.0, np.float32), np.full(2, 2.0, np.float32), np.zeros(1), np.ones(1))
    d = hazards.discs(centres, radii, 0.5, norm)
    plans = norm.norm_obs(np.array([[[3.0, 0.0], [1.4, 0.0]], [[3.0, 0.0], [1.6, 0.0]]], np.float32))
    np.testing.assert_array_equal(hazards.entered(jnp.asarray(plans), d), [1.0, 0.0])  # raw 1.4 < 1.5 <= 1.6
    assert hazards.discs(np.zeros((0, 2)), np.zeros(0), 0.5, norm) is None


@dataclasses.dataclass(frozen=True)
class StillGCTM:
    def G(self, params, x, t, s, cond):  # plans are their prior (the line) plus the latent
        return x


def test_plan_stays_out_of_a_disc_on_the_straight_line():
    pm = PlannerModel(gctm=StillGCTM(), critic_net=None, obs_dim=2, act_dim=1, horizon=8, discount=0.99)
    pc = PlannerConfig(num_candidates=64, top_m=1, refine_steps=0, beta=0.0, coarse_times=(0.5, 0.0))
    start, goal = jnp.zeros((1, 2)), jnp.array([[2.0, 0.0]])
    norm = Normalizer(np.zeros(2, np.float32), np.ones(2, np.float32), np.zeros(1), np.ones(1))
    d = hazards.discs(np.array([[1.0, 0.0]]), np.array([0.2]), 0.1, norm)  # the line passes x = 0.86, 1.14
    args = (start, goal, jnp.ones(1, jnp.int32), jax.random.PRNGKey(0))
    free = plan(make(pm, {}, pc=pc), *args)
    safe = plan(make(pm, {}, pc=pc, routing=Routing(discs=d)), *args)
    assert float(hazards.entered(free.states, d)[0]) == 1.0  # the closest endpoint goes through the disc
    assert float(hazards.entered(safe.states, d)[0]) == 0.0
    scores = np.asarray(safe.candidate_scores[0])
    assert (scores >= hazards.PENALTY).any() and float(safe.score[0]) < hazards.PENALTY
    # The penalty is the only difference: the same candidates (same key), the same terminal errors beside it.
    entered = np.asarray(free.candidate_scores[0]) != scores
    np.testing.assert_allclose(
        scores[entered] - np.asarray(free.candidate_scores[0])[entered], hazards.PENALTY, atol=1e-2
    )
