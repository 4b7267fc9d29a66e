"""One start-goal query, decided exactly as an evaluation's first decision is, and timed (`mcplanner plan`)."""

import dataclasses
import time

import jax
import numpy as np

from mcplanner.planners import routing as routing_lib
from mcplanner.planners.decision import decide
from mcplanner.planners.planner import make_planner


@dataclasses.dataclass
class QueryResult:
    coarse: np.ndarray | None  # [H, obs] the coarse plan's states (raw units); None where it was not needed
    dense: np.ndarray  # [H, obs] the dense plan's states (raw units)
    target: np.ndarray  # [obs] the coarse level's target: the goal, or the waypoint routed through (raw units)
    stride: int  # the coarse stride
    route: float | None  # estimated steps to the goal; None where the waypoint graph connects no path
    latency_ms: float  # median decision latency after compilation
    build_seconds: float  # building the routing layer (once per run, not per decision)
    waypoints: int  # waypoints the planner may route through (0: no routing)


def plan_query(trained, config, start, goal, seed=0, force_stride=None, repeats=10, coarse=None):
    """start, goal [obs] raw units -> QueryResult, planned with `config` (a Config) on the trained run (`coarse`:
    the TrainedModel of planner.coarse_run, as make_planner takes it)."""
    t0 = time.perf_counter()
    planner = make_planner(trained, config, coarse)
    norm = trained.normalizer
    s, g = norm.norm_obs(np.asarray(start, np.float32)[None]), norm.norm_obs(np.asarray(goal, np.float32)[None])
    to_goal = routing_lib.to_goals(planner, g)
    build_seconds = time.perf_counter() - t0
    key = jax.random.PRNGKey(seed)

    def call(k):
        return decide(planner, s, g, k, to_goal=to_goal, force_stride=force_stride)

    jax.block_until_ready(call(key))  # compile
    times = []
    for i in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(call(jax.random.fold_in(key, i)))
        times.append(time.perf_counter() - t)
    d = call(key)
    return QueryResult(
        coarse=norm.denorm_obs(np.asarray(d.coarse.states[0])) if bool(d.coarse_used[0]) else None,
        dense=norm.denorm_obs(np.asarray(d.dense.states[0])),
        target=norm.denorm_obs(np.asarray(d.target[0])),
        stride=int(d.stride[0]),
        route=float(d.route[0]) if bool(d.route_found[0]) else None,
        latency_ms=1000 * float(np.median(times)),
        build_seconds=build_seconds,
        waypoints=0 if planner.routing.waypoints is None else int(planner.routing.waypoints.shape[0]),
    )
