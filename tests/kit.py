"""Small builders the tests share: a Planner from parts, and toy networks whose outputs are known in closed form."""

import dataclasses

import jax.numpy as jnp

from mcplanner.configs import PlannerConfig, RoutingConfig
from mcplanner.planners.planner import Planner, PlannerModel
from mcplanner.planners.routing import Routing


@dataclasses.dataclass(frozen=True)
class ToyGCTM:
    """G(x, t, s) = x + (t - s) * tanh(w x): a smooth, eps-dependent toy map (not consistent)."""

    def G(self, params, x, t, s, cond):
        w = params['w']
        return x + ((t - s)[:, None, None]) * jnp.tanh(w * x)


@dataclasses.dataclass(frozen=True)
class EuclidCritic:
    """V(s, g) = -||s - g||: a critic whose values are known in closed form."""

    def apply(self, params, s, g):
        return -jnp.linalg.norm(s - g, axis=-1)


def toy_model(critic=None, obs_dim=2, act_dim=1, horizon=6):
    return PlannerModel(
        gctm=ToyGCTM(), critic_net=critic, obs_dim=obs_dim, act_dim=act_dim, horizon=horizon, discount=0.99
    )


def make(pm, params, critic_params=None, pc=None, rc=None, routing=None, strides=(1,), sigma=0.3):
    """A Planner from its parts (what planners/planner.make_planner builds from a trained run)."""
    return Planner(
        params=params,
        critic_params=critic_params,
        routing=routing or Routing(),
        model=pm,
        config=pc or PlannerConfig(),
        routing_config=rc or RoutingConfig(),
        strides=tuple(strides),
        sigma=float(sigma),
    )
