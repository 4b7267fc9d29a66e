"""`mcplanner plan DATASET --checkpoint DIR --start X,Y --goal X,Y` (or `--task K`): one query, its latency and
a picture."""

import os
import time

import jax
import numpy as np

from mcplanner.cli.common import add_planner_overrides, planner_from_args
from mcplanner.control.closed_loop import prepare_routing
from mcplanner.control.hierarchy import hierarchical_plan
from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.errors import UserError
from mcplanner.evaluation.plots import plot_plan
from mcplanner.evaluation.protocol import make_eval_env, routing_data
from mcplanner.planners.mcplanner import planner_model


def add_parser(sub):
    p = sub.add_parser(
        'plan',
        help='plan one start-goal query and save a picture',
        description='Plan one query with a trained run (pointmaze datasets) exactly as `mcplanner eval` makes its '
        "first decision (the run's planner, routed through its waypoint graph where the planner has one): "
        'prints the decision latency (median of repeated calls after compilation; the graph is built once '
        'beforehand, as in an evaluation) and saves a PNG.',
    )
    p.add_argument('dataset')
    p.add_argument('--checkpoint', required=True, metavar='DIR')
    p.add_argument('--start', default=None, help='X,Y in maze coordinates')
    p.add_argument('--goal', default=None, help='X,Y in maze coordinates')
    p.add_argument('--task', type=int, default=None, help='use the start and goal of OGBench task K (1-5)')
    p.add_argument('--stride', type=int, default=None, help='force the coarse stride (default: from the critic)')
    p.add_argument('--seed', type=int, default=0)
    add_planner_overrides(p)
    p.add_argument('--out', default=None, help='PNG path (default: DIR/plan.png)')
    p.set_defaults(func=run)


def parse_xy(text, name):
    try:
        xy = np.array([float(v) for v in text.split(',')], np.float32)
    except ValueError as e:
        raise UserError(f'--{name} {text!r}: expected two numbers X,Y, e.g. --{name} 0,0') from e
    if xy.shape != (2,) or not np.isfinite(xy).all():
        raise UserError(f'--{name} {text!r}: expected two finite numbers X,Y')
    return xy


def check_free(geometry, xy, name):
    if geometry.in_wall(xy[None])[0]:
        i, j = (int(v[0]) for v in geometry.xy_to_ij(xy[None]))
        free = geometry.ij_to_xy(geometry.free_cells[0])
        raise UserError(
            f'--{name} {xy[0]:g},{xy[1]:g} lies in a wall or outside the maze (cell {i},{j}); '
            f'pick a free cell, e.g. {free[0]:g},{free[1]:g}'
        )


def run(args):
    from mcplanner.training.components import load_trained

    if not args.dataset.startswith('pointmaze'):
        raise UserError('mcplanner plan draws maze plans; it supports pointmaze datasets')
    trained = load_trained(args.checkpoint)
    if trained.dataset != args.dataset:
        raise UserError(f'{args.checkpoint} was trained on {trained.dataset}, not {args.dataset}')
    env = make_eval_env(args.dataset)
    geometry = MazeGeometry.from_env(env)
    if args.task is not None:
        if not 1 <= args.task <= 5:
            raise UserError(f'--task {args.task}: OGBench tasks are 1 to 5')
        info = env.unwrapped.task_infos[args.task - 1]
        start, goal = np.asarray(info['init_xy'], np.float32), np.asarray(info['goal_xy'], np.float32)
    elif args.start is None or args.goal is None:
        raise UserError('give --start X,Y and --goal X,Y, or --task K')
    else:
        start, goal = parse_xy(args.start, 'start'), parse_xy(args.goal, 'goal')
    check_free(geometry, start, 'start')
    check_free(geometry, goal, 'goal')
    env.close()
    pm = planner_model(trained)
    norm = trained.normalizer
    pc = planner_from_args(args, trained.config)
    strides = tuple(trained.strides)
    if args.stride is not None and args.stride not in strides:
        raise UserError(f'--stride {args.stride}: this run was trained on strides {list(strides)}')
    s, g = norm.norm_obs(start[None]), norm.norm_obs(goal[None])
    routing = prepare_routing(trained, pm, pc, goal[None], **routing_data(trained, pc))

    def call(key):
        return hierarchical_plan(
            pm,
            trained.params,
            trained.critic_params,
            s,
            g,
            key,
            pc=pc,
            sigma=trained.config.model.prior_sigma,
            strides=strides,
            force_stride=args.stride,
            **routing.plan_kwargs(np.zeros(1, np.int64)),
        )

    key = jax.random.PRNGKey(args.seed)
    jax.block_until_ready(call(key))  # compile
    times = []
    for i in range(10):
        t = time.perf_counter()
        out = jax.block_until_ready(call(jax.random.fold_in(key, i)))
        times.append(time.perf_counter() - t)
    dense, coarse, stride, subgoal, route = call(key)
    latency = 1000 * float(np.median(times))
    path = args.out or os.path.join(args.checkpoint, 'plan.png')
    plot_plan(
        path,
        geometry,
        start,
        goal,
        coarse=norm.denorm_obs(np.asarray(coarse.states[0])),
        dense=norm.denorm_obs(np.asarray(dense.states[0])),
        title=f'{args.dataset}: coarse stride {int(stride[0])}, {latency:.1f} ms per decision',
    )
    walls = int(geometry.in_wall(norm.denorm_obs(np.asarray(coarse.states[0]))).sum())
    print(
        f'decision latency: {latency:.2f} ms (median of 10, N={pc.num_candidates}, K={len(pc.coarse_times)}, '
        f'r={pc.refine_steps}; coarse + dense level)'
    )
    print(
        f'coarse stride {int(stride[0])}; coarse keyframes in walls: {walls}/{coarse.states.shape[1]}; '
        f'estimated route to the goal: {float(route[0]):.0f} steps'
    )
    if routing.waypoints is not None:
        target = norm.denorm_obs(np.asarray(coarse.states[0, -1]))
        print(
            f'routed through {routing.waypoints.shape[0]} waypoints (graph built once in {routing.seconds:.1f} s); '
            f'coarse target {target[0]:.2f},{target[1]:.2f}'
        )
    print(f'picture: {path}')
    del out
    return 0
