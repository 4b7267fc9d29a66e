"""`mcplanner plan DATASET --checkpoint DIR --start X,Y --goal X,Y` (or `--task K`): one query, its latency and
a picture."""

import os

import numpy as np

from mcplanner.cli.common import add_planner_overrides, planning_from_args
from mcplanner.data.maze_geometry import MazeGeometry
from mcplanner.data.registry import has_maze
from mcplanner.env_reset import seeded_reset
from mcplanner.errors import UserError
from mcplanner.evaluation.plots import plot_plan
from mcplanner.evaluation.protocol import make_eval_env


def add_parser(sub):
    p = sub.add_parser(
        'plan',
        help='plan one start-goal query and save a picture',
        description='Plan one query with a trained run (pointmaze and antmaze datasets; the ant stands at the '
        'given xy in its reset pose) exactly as `mcplanner eval` makes its '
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


def query_xy(args, env):
    """(start, goal) raw xy of --task or --start/--goal."""
    if args.task is not None:
        if not 1 <= args.task <= 5:
            raise UserError(f'--task {args.task}: OGBench tasks are 1 to 5')
        info = env.unwrapped.task_infos[args.task - 1]
        return np.asarray(info['init_xy'], np.float32), np.asarray(info['goal_xy'], np.float32)
    if args.start is None or args.goal is None:
        raise UserError('give --start X,Y and --goal X,Y, or --task K')
    return parse_xy(args.start, 'start'), parse_xy(args.goal, 'goal')


def full_states(env, start_xy, goal_xy):
    """(start, goal) observations for xy positions: the reset observation and goal of task 1 with their xy
    replaced (PointMaze: the xy itself; AntMaze: the ant in its reset pose, the goal as the env gives it, the same
    at every call: env_reset.seeded_reset)."""
    ob, info = seeded_reset(env, 0, dict(task_id=1))
    start, goal = np.array(ob, np.float32), np.array(info['goal'], np.float32)
    start[:2], goal[:2] = start_xy, goal_xy
    return start, goal


def run(args):
    from mcplanner.planners.query import plan_query
    from mcplanner.training.components import load_coarse_run, load_trained

    if not has_maze(args.dataset):
        raise UserError('mcplanner plan draws maze plans; it supports pointmaze and antmaze datasets')
    trained = load_trained(args.checkpoint)
    if trained.dataset != args.dataset:
        raise UserError(f'{args.checkpoint} was trained on {trained.dataset}, not {args.dataset}')
    if args.stride is not None and args.stride not in trained.strides:
        raise UserError(f'--stride {args.stride}: this run was trained on strides {list(trained.strides)}')
    env = make_eval_env(args.dataset)
    geometry = MazeGeometry.from_env(env)
    start_xy, goal_xy = query_xy(args, env)
    check_free(geometry, start_xy, 'start')
    check_free(geometry, goal_xy, 'goal')
    start, goal = full_states(env, start_xy, goal_xy)
    env.close()
    config, _ = planning_from_args(args, trained.config)
    q = plan_query(trained, config, start, goal, args.seed, args.stride, coarse=load_coarse_run(config))
    path = args.out or os.path.join(args.checkpoint, 'plan.png')
    title = f'{args.dataset}: coarse stride {q.stride}, {q.latency_ms:.1f} ms per decision'
    plot_plan(path, geometry, start, goal, coarse=q.coarse, dense=q.dense, title=title)
    pc = config.planner
    print(
        f'decision latency: {q.latency_ms:.2f} ms (median of 10, N={pc.num_candidates}, K={len(pc.coarse_times)}, '
        f'r={pc.refine_steps}; coarse + dense level)'
    )
    if q.coarse is None:
        print(f'the target is within one dense window: no coarse plan needed (stride {q.stride})')
    else:
        walls = int(geometry.in_wall(q.coarse).sum())
        print(f'coarse stride {q.stride}; coarse keyframes in walls: {walls}/{len(q.coarse)}')
    if q.route is None:
        print(
            'no route found: the waypoint graph connects no path from the start to the goal; the coarse level '
            'heads for the reachable waypoint the critic puts nearest the goal'
        )
    else:
        print(f'estimated route to the goal: {q.route:.0f} steps')
    if q.waypoints:
        print(
            f'routed through {q.waypoints} waypoints (routing built once in {q.build_seconds:.1f} s); '
            f"the coarse level's target {q.target[0]:.2f},{q.target[1]:.2f}"
        )
    print(f'picture: {path}')
    return 0
