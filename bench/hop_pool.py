"""What `routing.hop_pool` changes in a run's routed targets, and what it saves: the same queries routed with the
critic over all W waypoints (hop_pool 0) and over each state's nearest `hop_pool` of them.

    python bench/hop_pool.py --checkpoint RUN [--pools 256 128 64 32] [--queries 256] [--seed 0] [--out F]

Queries are training states paired with training states of other episodes (so most goals are far), normalized.
For each pool: the share of queries whose coarse target is the same waypoint (or goal) as with all W, the share
whose route length (steps to the goal along the graph) agrees within 1%, and the milliseconds of one batched
target choice, all timed round-robin in one run (bench/common.py).
"""

import argparse
import dataclasses
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from mcplanner import hardware
from mcplanner.data import files
from mcplanner.planners import routing as routing_lib
from mcplanner.planners.decision import coarse_target
from mcplanner.planners.planner import make_planner
from mcplanner.storage import write_json
from mcplanner.training.components import load_trained

sys.path.insert(0, __file__.rsplit('/', 1)[0])
from common import time_calls  # noqa: E402

_target = jax.jit(coarse_target)


def queries(trained, count, seed):
    """(obs, goal) [count, obs] normalized: random training states, each with a state of another episode."""
    train, _ = files.load_pair(trained.dataset, trained.dataset_dir)
    obs = np.asarray(train['observations'], np.float32)
    episode = files.episode_ids(train['terminals'])
    rng = np.random.default_rng(seed)
    a = rng.integers(0, len(obs), count)
    b = rng.integers(0, len(obs), count)
    b = np.where(episode[a] == episode[b], (b + len(obs) // 2) % len(obs), b)
    norm = trained.normalizer
    return jnp.asarray(norm.norm_obs(obs[a])), jnp.asarray(norm.norm_obs(obs[b]))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--checkpoint', required=True, help='a trained run folder (routing from its own config)')
    p.add_argument('--pools', type=int, nargs='+', default=[256, 128, 64, 32])
    p.add_argument('--queries', type=int, default=256)
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--out', default=None)
    args = p.parse_args()
    t0 = time.time()
    trained = load_trained(args.checkpoint)
    exact = make_planner(
        trained, dataclasses.replace(trained.config, routing=dataclasses.replace(trained.config.routing, hop_pool=0))
    )
    if exact.routing.graph is None:
        raise SystemExit(f'{args.checkpoint} routes without a waypoint graph (routing.edge 0): hop_pool does nothing')
    obs, goal = queries(trained, args.queries, args.seed)
    to_goal = jnp.asarray(routing_lib.to_goals(exact, goal))
    planners = {0: exact} | {
        k: exact.replace(routing_config=dataclasses.replace(exact.routing_config, hop_pool=k)) for k in args.pools
    }
    outs = {k: _target(pl, obs, goal, to_goal) for k, pl in planners.items()}
    ms = time_calls({k: (lambda pl=pl: _target(pl, obs, goal, to_goal)[0]) for k, pl in planners.items()}, 3, 3)
    base_target, _, base_route, _ = (np.asarray(a) for a in outs[0])
    rows = []
    for k, (target, _, route, _) in outs.items():
        target, route = np.asarray(target), np.asarray(route)
        same = np.all(np.isclose(target, base_target, atol=1e-6), axis=1)
        close = np.isclose(route, base_route, rtol=0.01)
        rows.append(
            {
                'hop_pool': k,
                'same_target': float(same.mean()),
                'route_within_1pct': float(close.mean()),
                'ms_per_batch': 1000 * ms[k],
            }
        )
        print(
            f'hop_pool {k:5d}: same target {100 * same.mean():5.1f}%, route within 1% {100 * close.mean():5.1f}%, '
            f'{1000 * ms[k]:8.1f} ms per {args.queries} queries'
        )
    if args.out:
        write_json(
            args.out,
            {
                **hardware.provenance(),
                'checkpoint': args.checkpoint,
                'dataset': trained.dataset,
                'waypoints': int(exact.routing.waypoints.shape[0]),
                'queries': args.queries,
                'seed': args.seed,
                'rows': rows,
                'wall_s': round(time.time() - t0, 1),
            },
        )


if __name__ == '__main__':
    main()
