"""How trustworthy a run's waypoint graph is on a PointMaze: wrong edges, and routing with the model taken out.

    python bench/waypoint_graph.py --checkpoint RUN [--waypoints 1024] [--draw random|cover] [--edges 2 3 4 6 8]
        [--reach 12] [--counts 512 1024 2048 4096] [--out F]

For each edge threshold: edges per waypoint, waypoints without an edge, and the edges that join cells two or more
BFS moves apart (a hop the point cannot make without passing a wall: the wormholes that shortest paths exploit).
Then, for OGBench's tasks 1-5 at the first threshold >= 4 (or the last), the chain of waypoints that
planners/routing/target.py would pick if every hop were executed exactly (each pick becomes the next state): whether it
reaches the goal, and in how many hops, against the BFS distance. That isolates the routing from the planner.
With --counts: for each number of waypoints W, the share of waypoint pairs the graph connects at that threshold
(a sparse graph leaves pairs with no path, which then fall back to the critic's direct estimate); larger mazes
need more waypoints for the same density.
"""

import argparse

import jax.numpy as jnp
import numpy as np
from scipy.sparse.csgraph import connected_components

from mcplanner import hardware
from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.evaluation.protocol import make_eval_env
from mcplanner.planners.planner import planner_model
from mcplanner.planners.routing import Routing
from mcplanner.planners.routing import graph as waypoint_graph
from mcplanner.planners.routing import target as choice
from mcplanner.planners.routing.run_files import RunFiles
from mcplanner.storage import write_json
from mcplanner.training.components import load_trained


def routed_chain(pm, tm, pts_n, graph, start, goal, edge, reach, max_hops=60):
    """States visited by always jumping to the chosen waypoint; (reached, hops, path [raw xy])."""
    norm = tm.normalizer
    g = norm.norm_obs(goal[None])
    to_goal = waypoint_graph.distance_to_goals(pm, tm.critic_params, pts_n, graph, g, edge)
    cur, path = start, [start]
    for hop in range(max_hops):
        routing = Routing(waypoints=jnp.asarray(pts_n), graph=jnp.asarray(graph))
        t, *_ = choice.choose(
            pm, tm.critic_params, norm.norm_obs(cur[None]), g, routing, reach, edge, to_goal=jnp.asarray(to_goal)
        )
        nxt = norm.denorm_obs(np.asarray(t))[0]
        path.append(nxt)
        if np.allclose(nxt, goal):
            return True, hop + 1, path
        if np.allclose(nxt, cur):  # stuck: the same waypoint again
            return False, hop + 1, path
        cur = nxt
    return False, max_hops, path


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--checkpoint', required=True)
    p.add_argument('--waypoints', type=int, default=1024)
    p.add_argument('--draw', choices=('random', 'cover'), default='random', help='routing.draw')
    p.add_argument('--edges', type=float, nargs='+', default=[2, 3, 4, 6, 8])
    p.add_argument('--reach', type=float, default=12.0)
    p.add_argument('--counts', type=int, nargs='*', default=[], help='waypoint counts for the connectivity table')
    p.add_argument('--out', default=None)
    args = p.parse_args()
    tm = load_trained(args.checkpoint)
    if tm.critic_net is None:
        raise SystemExit(f'{args.checkpoint} has no critic; the graph is built from its distances')
    pm = planner_model(tm)
    env = make_eval_env(tm.dataset)
    geo = MazeGeometry.from_env(env)
    run_files = RunFiles(tm)
    pts = run_files.waypoints(args.waypoints, args.draw)
    pts_n = tm.normalizer.norm_obs(pts)
    cells = np.array([geo.cell_index(geo.xy_to_ij(x)) for x in pts])
    bfs = geo.dist[cells][:, cells]
    steps = waypoint_graph.pairwise_steps(pm, tm.critic_params, pts_n, pts_n)
    np.fill_diagonal(steps, np.inf)
    rows = []
    for edge in args.edges:
        e = steps <= edge
        rows.append(
            {
                'edge': edge,
                'edges_per_waypoint': float(e.sum(1).mean()),
                'isolated_share': float((e.sum(1) == 0).mean()),
                'edges': int(e.sum()),
                'edges_across_two_or_more_cells': int((e & (bfs >= 2)).sum()),
            }
        )
        print(rows[-1])
    edge = next((x for x in args.edges if x >= 4), args.edges[-1])
    graph = waypoint_graph.graph_distances(pm, tm.critic_params, pts_n, edge)
    tasks = []
    for k, info in enumerate(env.unwrapped.task_infos):
        start = np.asarray(info['init_xy'], np.float32)
        goal = np.asarray(info['goal_xy'], np.float32)
        reached, hops, path = routed_chain(pm, tm, pts_n, graph, start, goal, edge, args.reach)
        cell = lambda x: geo.cell_index(geo.xy_to_ij(x))  # noqa: E731
        tasks.append(
            {
                'task': k + 1,
                'reached': reached,
                'hops': hops,
                'bfs_cells_start_to_goal': int(geo.dist[cell(start), cell(goal)]),
                'hops_into_walls': int(sum(geo.in_wall(x) for x in path)),
            }
        )
        print(tasks[-1])
    env.close()
    connectivity = []
    for count in args.counts:
        sub = tm.normalizer.norm_obs(run_files.waypoints(count, args.draw))
        reach = np.isfinite(waypoint_graph.graph_distances(pm, tm.critic_params, sub, edge))
        n_comp, labels = connected_components(reach, directed=True, connection='strong')
        connectivity.append(
            {
                'waypoints': len(sub),
                'connected_pairs_share': float(reach.mean()),
                'strong_components': int(n_comp),
                'largest_component_share': float(np.bincount(labels).max() / len(sub)),
            }
        )
        print(connectivity[-1])
    out = {
        'checkpoint': args.checkpoint,
        'dataset': tm.dataset,
        'waypoints': len(pts),
        'draw': args.draw,
        'edges': rows,
        'routing': {'edge': edge, 'reach': args.reach, 'tasks': tasks},
        'connectivity': {'edge': edge, 'counts': connectivity},
        **hardware.provenance(),
    }
    if args.out:
        write_json(args.out, out)


if __name__ == '__main__':
    main()
