"""The Planner: what every decision of a trained run shares, built once per run.

A flax struct, so that the jitted planner verbs (mcplanner.plan, decision.decide) take it as one argument: its
arrays (the EMA GCTM's params, the critic's, the routing layer's) are traced, its settings (the networks, the
planner and routing configs, the trained strides, the latent's scale) are static.

With planner.coarse_run, a second run's GCTM plans the coarse level (`Planner.coarse_level`): the paper's
MCPlanner-2 ablation (Sec. 5.3), a high-level model trained on the coarse strides only and a low-level one on
stride 1, where MCPlanner's one model serves both levels. Both runs must share the dataset, the horizon and so the
normalizer, so that one normalized state means the same to both models.
"""

import dataclasses

import flax
import numpy as np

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
    strides: tuple = flax.struct.field(pytree_node=False)  # the coarse level's choices (its model's trained strides)
    sigma: float = flax.struct.field(pytree_node=False)  # the latent's std (model.prior_sigma)
    inverse_params: dict | None = None  # the inverse-dynamics model's, with model.inverse_net
    coarse_level: 'Planner | None' = None  # with planner.coarse_run: the Planner of the coarse level's own model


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


def make_planner(trained, config=None, coarse=None):
    """The Planner of a trained run with `config` (a Config; default: the run's own), its routing built from the
    run's files (planners/routing). `coarse`: with planner.coarse_run, that run's TrainedModel
    (training/components.load_coarse_run), whose GCTM plans the coarse level."""
    config = config or trained.config
    if bool(config.planner.coarse_run) != (coarse is not None):
        raise ValueError('pass the TrainedModel of planner.coarse_run as `coarse` exactly when the config names one')
    configs.check_dataset(config, trained.dataset)
    strides = tuple(int(k) for k in trained.strides)
    if config.planner.dense_stride not in strides:
        raise UserError(
            f'planner.dense_stride {config.planner.dense_stride} is not a stride {trained.workdir} was trained on '
            f'{list(strides)}; pass --set planner.dense_stride=K with one of them'
        )
    pm = planner_model(trained, config)
    routing = routing_lib.build(trained, pm, config.routing)
    coarse = None if coarse is None else _coarse_level(trained, coarse, config, routing)
    return Planner(
        params=trained.params,
        critic_params=trained.critic_params,
        routing=routing,
        model=pm,
        config=config.planner,
        routing_config=config.routing,
        strides=strides if coarse is None else coarse.strides,
        sigma=float(trained.config.model.prior_sigma),
        inverse_params=trained.inverse_params if pm.inverse_net is not None else None,
        coarse_level=coarse,
    )


def _coarse_level(trained, other, config, routing):
    """The Planner of the coarse run `other`'s model for the coarse level of `trained`'s decisions: the same
    planner settings and routing (the teleporter discs its candidates are scored against), its own GCTM, critic
    and strides."""
    _check_same_space(trained, other, config.planner.coarse_run)
    own = dataclasses.replace(config.planner, coarse_run='', execute=configs.Execute.ACTIONS)
    pm = planner_model(other, dataclasses.replace(other.config, planner=own))
    return Planner(
        params=other.params,
        critic_params=other.critic_params,
        routing=routing,
        model=pm,
        config=own,
        routing_config=config.routing,
        strides=tuple(int(k) for k in other.strides),
        sigma=float(other.config.model.prior_sigma),
    )


def _check_same_space(trained, other, path):
    """UserError unless the coarse run `other` plans in the same normalized space as `trained`."""
    mine = (trained.dataset, trained.config.model.horizon, trained.obs_dim, trained.act_dim)
    theirs = (other.dataset, other.config.model.horizon, other.obs_dim, other.act_dim)
    if mine != theirs:
        raise UserError(
            f'planner.coarse_run {path} is a run of (dataset, horizon, obs dim, act dim) {theirs}, this one of '
            f'{mine}; train the coarse model on the same dataset and horizon'
        )
    if other.config.train.method != configs.Method.MCPLANNER:
        raise UserError(f'planner.coarse_run {path} is a {other.config.train.method} run; it must be a GCTM')
    a, b = trained.normalizer.to_dict(), other.normalizer.to_dict()
    if any(not np.allclose(a[k], b[k]) for k in a):
        raise UserError(
            f'planner.coarse_run {path} normalizes states differently from {trained.workdir} (trained on other '
            'data); train both on the same dataset files'
        )
