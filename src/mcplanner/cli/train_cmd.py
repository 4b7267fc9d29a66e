"""`mcplanner train DATASET`: train the GCTM planner and its critic, with checkpoints and logs."""

import dataclasses
import json

from mcplanner import configs
from mcplanner.cli.common import (
    add_config_args,
    add_device_args,
    command_line,
    config_from_args,
    default_workdir,
    init_devices,
)
from mcplanner.training.loop import train


def add_parser(sub):
    p = sub.add_parser(
        'train',
        help='train MCPlanner (GCTM + critic) on a dataset',
        description='Train the GCTM (Alg. 1: L_GCTM + L_FM + L_MS + L_ctrl, OT pairing) and the critic. '
        'Writes checkpoints, metrics.csv and the resolved config under --workdir.',
    )
    p.add_argument('dataset', help='dataset name, e.g. pointmaze-medium-navigate-v0')
    add_config_args(p)
    p.add_argument(
        '--method',
        default='mcplanner',
        choices=[m.value for m in configs.Method],
        help="the trajectory model: MCPlanner's GCTM or a baseline on the same backbone, data and critic, with "
        "the method's own defaults (configs.METHOD_DEFAULTS) under --set (default: mcplanner)",
    )
    p.add_argument('--seed', type=int, default=None, help="training seed (default: the config's train.seed)")
    p.add_argument(
        '--workdir', default=None, help="default: runs/DATASET/CONFIG-seedSEED (a baseline's: METHOD-CONFIG-seedSEED)"
    )
    p.add_argument('--dataset-dir', default=None)
    p.add_argument('--resume', action='store_true', help='continue from the last checkpoint in --workdir')
    p.add_argument('--tensorboard', action='store_true', help='also write TensorBoard logs (needs tensorboardX)')
    only = p.add_mutually_exclusive_group()
    only.add_argument(
        '--critic-only',
        action='store_true',
        help='train only the critic (its own phase, into WORKDIR/critic), e.g. for a run trained without one',
    )
    only.add_argument(
        '--inverse-only',
        action='store_true',
        help='train only the inverse-dynamics model (its own phase, into WORKDIR/inverse), e.g. to execute a '
        'trained MCPlanner run through it with `eval --set planner.execute=inverse`',
    )
    add_device_args(p, multi_host=True)
    p.add_argument('--no-progress', action='store_true')
    p.set_defaults(func=run)


def run(args):
    init_devices(args)
    config = config_from_args(args, args.dataset)
    if args.seed is not None:
        config = dataclasses.replace(config, train=dataclasses.replace(config.train, seed=args.seed))
    workdir = args.workdir or default_workdir(args.dataset, config.name, config.train.seed, config.train.method)
    summary = train(
        config,
        args.dataset,
        workdir,
        args.dataset_dir,
        resume=args.resume,
        show_progress=not args.no_progress,
        tensorboard=args.tensorboard,
        critic_only=args.critic_only,
        inverse_only=args.inverse_only,
        devices=args.devices,
    )
    summary['command'] = command_line()
    print(json.dumps(summary, indent=2))
    return 0
