"""Routing far goals through dataset states (the `routing` config section; all off in the paper's planner).

A coarse plan spans at most (H - 1) * k_max environment steps; a goal beyond that is beyond one plan. The routing
layer hands the coarse level a nearer target instead: a waypoint (a stored training state, nodes.py), chosen by
the critic (target.py), along a graph of short critic hops (graph.py), in real steps (step_scale.py), in sight
through the cells the data visited (sight.py), and out of the data's teleporter gambles (hazards.py). Its arrays
are built once per run (`build`); the graph's distances to a batch of goals once per batch (`to_goals`).
"""

import flax
import numpy as np

from mcplanner.data.registry import position_dims
from mcplanner.planners.routing import graph as graph_lib
from mcplanner.planners.routing import hazards, sight, step_scale
from mcplanner.planners.routing.run_files import RunFiles


@flax.struct.dataclass
class Routing:
    """What every decision of a run shares beyond the model; a field is None where its feature is off."""

    waypoints: object = None  # [W, obs] normalized
    graph: object = None  # [W, W] shortest paths between waypoints (routing.edge > 0)
    knots: object = None  # the critic's steps -> real steps (routing.calibrate_steps)
    discs: object = None  # hazards.Discs (routing.avoid_jumps, where the data has gambles)
    sight: object = None  # sight.Sight (routing.line_of_sight)


def build(trained, pm, rc):
    """The Routing of a trained run for RoutingConfig `rc`, from its run files (run_files.py)."""
    if rc.waypoints <= 0 and not rc.avoid_jumps:
        return Routing()
    run, norm = RunFiles(trained), trained.normalizer
    waypoints = run.waypoints(rc.waypoints, rc.draw) if rc.waypoints > 0 else None
    discs = None
    if rc.avoid_jumps:
        centres, radii = run.gambles()
        discs = hazards.discs(centres, radii, rc.jump_margin, norm)
        if waypoints is not None and discs is not None:
            waypoints = waypoints[hazards.outside(waypoints, centres, radii, rc.jump_margin)]
    if waypoints is None or pm.critic_net is None:
        return Routing(discs=discs)
    waypoints_n = norm.norm_obs(waypoints)
    seen = sight.make(*run.support(), norm, rc.goal_slack, rc.sight_margin) if rc.line_of_sight else None
    knots = None
    if rc.calibrate_steps:
        # pairs that moved: hovering ones would inflate the unit (stitch)
        a, b, k = step_scale.moving(run.step_pairs(), dims=position_dims(trained.dataset))
        knots = step_scale.fit(pm, trained.critic_params, (norm.norm_obs(a), norm.norm_obs(b), k))
    paths = None
    if rc.edge > 0:
        make = lambda: graph_lib.graph_distances(pm, trained.critic_params, waypoints_n, rc.edge, knots, sight=seen)  # noqa: E731
        paths = run.graph(rc, trained.critic_params, make)
    return Routing(waypoints=waypoints_n, graph=paths, knots=knots, discs=discs, sight=seen)


def to_goals(planner, goals_n):
    """[E, W] each waypoint's graph distance to each goal [E, obs] (normalized), or None without a graph."""
    r = planner.routing
    if r.graph is None:
        return None
    return graph_lib.distance_to_goals(
        planner.model,
        planner.critic_params,
        r.waypoints,
        r.graph,
        np.asarray(goals_n, np.float32),
        planner.routing_config.edge,
        knots=r.knots,
        sight=r.sight,
    )
