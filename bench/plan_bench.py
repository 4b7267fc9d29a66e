"""Decision latency: MCPlanner (N 16, K 5, r 2) vs a Diffuser-style 100-step sampler on the same backbone.
The planner is timed with the config's planner.endpoint and with both endpoints (chain, jump) side by side, and
the two-level decision with and without routing through a 1,024-waypoint graph (edge 4, reach 12), with and
without line of sight through a support grid.

    python bench/plan_bench.py [--configs cpu paper] [--agents point ant] [--batch 64]
                               [--out docs/results/plan_bench.json]

--agents picks the state and action sizes: point (PointMaze, 2 / 2; rows under the config's name) and ant
(AntMaze, 29 / 8; rows under NAME_ant), all timed in the same run.

Latency is shape-bound, so networks are freshly initialized (no checkpoint needed). For each network: one query
and a batch of queries, for one planner call (one level) and for a full two-level decision (coarse + dense), and
the 100-step Euler sampler drawing the same N candidates, every program taking the parameters as an argument.
All timed round-robin in one run. The headline, `latency_ms_decision_single_query` and `speedup_vs_sampler`, is
the decision as evaluation makes it: routed, with line of sight (`speedup_call_vs_sampler`: one planner call).
"""

import argparse
import dataclasses
import functools
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from mcplanner import configs, hardware
from mcplanner.gctm.model import condition
from mcplanner.gctm.prior import linear_prior
from mcplanner.methods.flow_matching import euler_sample
from mcplanner.planners.decision import decide
from mcplanner.planners.mcplanner import plan
from mcplanner.planners.routing import Routing
from mcplanner.planners.routing import sight as sight_lib
from mcplanner.storage import write_json

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import fresh_planner, time_calls  # noqa: E402

AGENT_DIMS = {'point': (2, 2), 'ant': (29, 8)}  # (state, action) sizes of PointMaze's and AntMaze's agents
WAYPOINTS = 1024


def bench(name, batch, sampler_steps, agent='point'):
    obs_dim, act_dim = AGENT_DIMS[agent]
    config = configs.load(name)
    base = fresh_planner(name, obs_dim=obs_dim, act_dim=act_dim)
    pc, gctm, sigma = base.config, base.model.gctm, base.sigma
    key = jax.random.PRNGKey(0)
    h, n = config.model.horizon, pc.num_candidates

    def queries(b):
        r = np.random.default_rng(b)
        return tuple(jnp.asarray(r.normal(size=(b, obs_dim)), jnp.float32) for _ in range(2))

    # Routing through a 1,024-waypoint graph (shapes are what cost, so random values), and the same with line of
    # sight through a support grid the size of the giant maze's (96 x 72 cells of 0.5; random occupancy).
    r = np.random.default_rng(7)
    pts = jnp.asarray(r.normal(size=(WAYPOINTS, obs_dim)), jnp.float32)
    graph = jnp.asarray(r.uniform(0, 100, size=(WAYPOINTS, WAYPOINTS)), jnp.float32)
    sight = sight_lib.Sight(
        jnp.asarray(r.uniform(size=(96, 72)) < 0.6),
        jnp.float32([-4.0, -4.0]),
        jnp.float32(0.5),
        jnp.zeros(2, jnp.float32),
        jnp.full(2, 12.0, jnp.float32),
    )
    rc = configs.RoutingConfig(waypoints=WAYPOINTS, edge=4, reach=12)
    routed = {
        'graph': base.replace(routing=Routing(waypoints=pts, graph=graph), routing_config=rc),
        'sight': base.replace(routing=Routing(waypoints=pts, graph=graph, sight=sight), routing_config=rc),
    }

    # The parameters are an argument, as they are to the planner: closed over, XLA compiles them in as constants,
    # which made the sampler 15-20% faster here and the comparison unequal.
    sampler = jax.jit(lambda params, x, c: euler_sample(gctm.denoiser(params, c), x, sampler_steps))
    fns = {}
    for b in (1, batch):
        s, g = queries(b)
        stride = jnp.full((b,), 4, jnp.int32)
        to_goal = jnp.asarray(r.uniform(0, 100, size=(b, WAYPOINTS)), jnp.float32)
        fns[f'mcplanner_b{b}'] = lambda s=s, g=g, st=stride: plan(base, s, g, st, key).actions
        # Both ways of scoring candidates: the chain's endpoint (Alg. 2) and the one-call jump G(x1, 1, 0).
        for endpoint in configs.Endpoint:
            pe = base.replace(config=dataclasses.replace(pc, endpoint=endpoint))
            fns[f'{endpoint}_b{b}'] = lambda s=s, g=g, st=stride, pe=pe: plan(pe, s, g, st, key).actions
        # The plan alone, without decoding the winner's coarse subgoals (what the dense level calls).
        fns[f'plan_only_b{b}'] = lambda s=s, g=g, st=stride: plan(base, s, g, st, key, with_hierarchy=False).actions
        fns[f'decision_b{b}'] = lambda s=s, g=g: decide(base, s, g, key).dense.actions
        for label, planner in routed.items():
            fns[f'decision_{label}_b{b}'] = functools.partial(
                lambda p, s, g, tg: decide(p, s, g, key, to_goal=tg).dense.actions, planner, s, g, to_goal
            )
        latent = sigma * jax.random.normal(key, (b * n, h, obs_dim + act_dim))
        x1 = jnp.repeat(linear_prior(s, g, h, act_dim), n, axis=0) + latent
        cond = jnp.repeat(condition(s, g, stride), n, axis=0)
        fns[f'sampler{sampler_steps}_b{b}'] = lambda x1=x1, cond=cond: sampler(base.params, x1, cond)
    seconds = time_calls(fns, repeats=5, rounds=5)
    ms = {k: 1000 * v for k, v in seconds.items()}
    return {
        'config': name,
        'agent': agent,
        'state_action_dims': [obs_dim, act_dim],
        'num_candidates': n,
        'coarse_times': len(pc.coarse_times),
        'refine_steps': pc.refine_steps,
        'top_m': pc.top_m,
        'latency_ms': ms,
        'latency_ms_single_query': ms['mcplanner_b1'],
        # The decision as evaluation makes it: routing through the waypoint graph with line of sight included.
        'latency_ms_decision_single_query': ms['decision_sight_b1'],
        'latency_ms_decision_unrouted_single_query': ms['decision_b1'],
        'latency_ms_decision_graph_single_query': ms['decision_graph_b1'],
        'latency_ms_decision_sight_single_query': ms['decision_sight_b1'],
        'latency_ms_plan_only_single_query': ms['plan_only_b1'],
        'latency_ms_chain_single_query': ms['chain_b1'],
        'latency_ms_jump_single_query': ms['jump_b1'],
        'endpoint': pc.endpoint,
        f'latency_ms_{sampler_steps}_step_sampler': ms[f'sampler{sampler_steps}_b1'],
        'speedup_vs_sampler': ms[f'sampler{sampler_steps}_b1'] / ms['decision_sight_b1'],
        'speedup_call_vs_sampler': ms[f'sampler{sampler_steps}_b1'] / ms['mcplanner_b1'],
        'speedup_chain_vs_sampler': ms[f'sampler{sampler_steps}_b1'] / ms['chain_b1'],
        'batch': batch,
        'per_query_ms_batched': ms[f'mcplanner_b{batch}'] / batch,
    }


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--configs', nargs='+', default=['cpu', 'paper'])
    p.add_argument('--agents', nargs='+', default=['point'], choices=sorted(AGENT_DIMS))
    p.add_argument('--batch', type=int, default=64)
    p.add_argument('--sampler-steps', type=int, default=100)
    p.add_argument('--out', default=None)
    args = p.parse_args()
    t0 = time.time()
    rows = {
        name if agent == 'point' else f'{name}_{agent}': bench(name, args.batch, args.sampler_steps, agent)
        for name in args.configs
        for agent in args.agents
    }
    for r in rows.values():
        print(
            f'{r["config"]:6s} {r["agent"]:5s} MCPlanner call ({r["endpoint"]}) '
            f'{r["latency_ms_single_query"]:7.2f} ms (1 query), '
            f'{r["per_query_ms_batched"]:6.2f} ms/query batched x{r["batch"]}; without subgoal decoding '
            f'{r["latency_ms_plan_only_single_query"]:7.2f} ms; scored on the chain / jump '
            f'{r["latency_ms_chain_single_query"]:7.2f} / {r["latency_ms_jump_single_query"]:7.2f} ms; two-level '
            f'decision {r["latency_ms_decision_unrouted_single_query"]:7.2f} ms (with the waypoint graph '
            f'{r["latency_ms_decision_graph_single_query"]:7.2f} ms, and with line of sight '
            f'{r["latency_ms_decision_single_query"]:7.2f} ms); {args.sampler_steps}-step sampler '
            f'{r[f"latency_ms_{args.sampler_steps}_step_sampler"]:8.2f} ms -> {r["speedup_vs_sampler"]:.1f}x '
            f'the routed decision, {r["speedup_call_vs_sampler"]:.1f}x one call'
        )
    main_row = rows.get('cpu', next(iter(rows.values())))
    out = {
        **hardware.provenance(),
        'configs': rows,
        'latency_ms_single_query': main_row['latency_ms_single_query'],
        'latency_ms_100_step_sampler': main_row.get('latency_ms_100_step_sampler'),
        'speedup_vs_100_step': main_row['speedup_vs_sampler'],
        'wall_s': round(time.time() - t0, 1),
    }
    if args.out:
        write_json(args.out, out)


if __name__ == '__main__':
    main()
