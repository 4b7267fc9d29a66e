"""`mcplanner expert train|eval ant`: the SAC ant expert that AntMaze datasets are collected with."""

import dataclasses
import os

from mcplanner import hardware
from mcplanner.cli.common import command_line
from mcplanner.errors import UserError
from mcplanner.storage import write_json

AGENTS = ('ant',)
DEFAULT_WORKDIR = 'runs/experts/{agent}'


def add_parser(sub):
    p = sub.add_parser(
        'expert',
        help='train and check the SAC expert that collects AntMaze data',
        description="SAC on OGBench's directional ant (online-ant-xy-v0), the expert behind the AntMaze datasets; "
        'then `mcplanner data make antmaze-...` uses it.',
    )
    esub = p.add_subparsers(dest='expert_cmd', required=True)
    tr = esub.add_parser('train', help='train (or --resume) the expert; checkpoints and episodes.csv in --workdir')
    tr.add_argument('agent', help='ant')
    tr.add_argument('--workdir', default=None, help='default: runs/experts/AGENT')
    tr.add_argument('--steps', type=int, default=None, help='environment steps (default 400000, as OGBench)')
    tr.add_argument('--seed', type=int, default=0)
    tr.add_argument('--resume', action='store_true', help='continue from the last checkpoint in --workdir')
    tr.add_argument('--checkpoint-every', type=int, default=None)
    tr.set_defaults(func=run_train)
    ev = esub.add_parser('eval', help='direction following on the open floor and goal reaching in an AntMaze')
    ev.add_argument('agent', help='ant')
    ev.add_argument('--workdir', default=None, help='default: runs/experts/AGENT')
    ev.add_argument('--maze', default='antmaze-medium-v0')
    ev.add_argument('--episodes', type=int, default=50, help='maze episodes (navigate protocol, no noise)')
    ev.add_argument('--direction-episodes', type=int, default=5)
    ev.add_argument('--seed', type=int, default=0)
    ev.add_argument('--output', default=None, help='write the JSON summary here (e.g. docs/results/ant_expert.json)')
    ev.set_defaults(func=run_eval)


def _check_agent(agent):
    if agent not in AGENTS:
        raise UserError(f'unknown expert agent {agent!r}; supported: {", ".join(AGENTS)}')


def run_train(args):
    from mcplanner.expert.train import ExpertConfig, train_expert

    _check_agent(args.agent)
    config = ExpertConfig(seed=args.seed)
    if args.steps is not None:
        config = dataclasses.replace(config, steps=args.steps)
    if args.checkpoint_every is not None:
        config = dataclasses.replace(config, checkpoint_every=args.checkpoint_every)
    if config.checkpoint_every % config.update_every:
        raise UserError(f'--checkpoint-every must be a multiple of {config.update_every}')
    workdir = args.workdir or DEFAULT_WORKDIR.format(agent=args.agent)
    summary = train_expert(workdir, config, resume=args.resume)
    print(f'expert {args.agent}: {summary["steps"]} steps ({summary["steps_per_s"]} steps/s this run) -> {workdir}')
    return 0


def run_eval(args):
    import json

    from mcplanner.evaluation.expert import direction_following, maze_success
    from mcplanner.expert.train import load_expert, minutes_until

    _check_agent(args.agent)
    workdir = args.workdir or DEFAULT_WORKDIR.format(agent=args.agent)
    sac, actor, record = load_expert(workdir)
    out = {
        'agent': args.agent,
        'workdir': os.path.abspath(workdir),
        'train_steps': record['step'],
        'train_minutes': round(minutes_until(os.path.join(workdir, 'episodes.csv'), record['step']), 2),
        'direction': direction_following(sac, actor, episodes=args.direction_episodes, seed=args.seed),
        **maze_success(sac, actor, args.maze, args.episodes, seed=args.seed),
        'command': command_line(),
        'hardware': hardware.describe(),
    }
    print(json.dumps(out, indent=2))
    if args.output:
        write_json(args.output, out)
    return 0
