"""The Planner: what every decision of a trained run shares, built once per run.

A flax struct, so that the jitted planner verbs (mcplanner.plan, decision.decide) take it as one argument: its
arrays (the EMA GCTM's params, the critic's, the routing layer's) are traced, its settings (the networks, the
planner and routing configs, the trained strides, the latent's scale) are static.
"""

import dataclasses

import flax

from mcplanner import configs
from mcplanner.errors import UserError
from mcplanner.planners import routing as routing_lib


@dataclasses.dataclass(frozen=True)
class PlannerModel:
    """The networks and shapes of a trained run (hashable: a static part of the Planner)."""

    gctm: object
    critic_net: object | None
    obs_dim: int
    act_dim: int
    horizon: int
    discount: float
    method: str = 'mcplanner'  # the run's train.method: which model's plan verb the decision calls
    inverse_net: object | None = None  # a state-only baseline's inverse dynamics (methods/inverse_dynamics.py)


@flax.struct.dataclass
class Planner:
    params: dict  # the GCTM's EMA params
    critic_params: dict | None
    routing: routing_lib.Routing
    model: PlannerModel = flax.struct.field(pytree_node=False)
    config: configs.PlannerConfig = flax.struct.field(pytree_node=False)
    routing_config: configs.RoutingConfig = flax.struct.field(pytree_node=False)
    strides: tuple = flax.struct.field(pytree_node=False)  # the coarse level's choices (the run's trained strides)
    sigma: float = flax.struct.field(pytree_node=False)  # the latent's std (model.prior_sigma)
    inverse_params: dict | None = None  # the inverse-dynamics model's, with model.inverse_net


def planner_model(trained, config=None):
    """PlannerModel of a TrainedModel (training/components.load_trained) planned with `config` (default: the
    run's own): its inverse model is kept only where that config executes through it."""
    config = config or trained.config
    executes = configs.executes_inverse(config)
    if executes and trained.inverse_net is None:
        raise UserError(
            f'planner.execute is inverse but {trained.workdir} has no inverse-dynamics model (RUN/inverse); train '
            f'one with `mcplanner train {trained.dataset} --workdir {trained.workdir} --inverse-only`'
        )
    return PlannerModel(
        gctm=trained.gctm,
        critic_net=trained.critic_net,
        obs_dim=trained.obs_dim,
        act_dim=trained.act_dim,
        horizon=trained.config.model.horizon,
        discount=trained.config.critic.discount,
        method=str(trained.config.train.method),
        inverse_net=trained.inverse_net if executes else None,
    )


def make_planner(trained, config=None):
    """The Planner of a trained run with `config` (a Config; default: the run's own), its routing built from the
    run's files (planners/routing)."""
    config = config or trained.config
    configs.check_dataset(config, trained.dataset)
    strides = tuple(int(k) for k in trained.strides)
    if config.planner.dense_stride not in strides:
        raise UserError(
            f'planner.dense_stride {config.planner.dense_stride} is not a stride {trained.workdir} was trained on '
            f'{list(strides)}; pass --set planner.dense_stride=K with one of them'
        )
    pm = planner_model(trained, config)
    return Planner(
        params=trained.params,
        critic_params=trained.critic_params,
        routing=routing_lib.build(trained, pm, config.routing),
        model=pm,
        config=config.planner,
        routing_config=config.routing,
        strides=strides,
        sigma=float(trained.config.model.prior_sigma),
        inverse_params=trained.inverse_params if pm.inverse_net is not None else None,
    )
