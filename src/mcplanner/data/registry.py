"""The OGBench datasets this project can generate, with their published collection protocol.

Numbers are OGBench's (see shared/REFERENCE.md section 1): episodes x steps for the train split, 10% more
episodes for the validation split, and the oracle's noise.
"""

import dataclasses
import os

from mcplanner.errors import UserError

DEFAULT_DATASET_DIR = '~/.ogbench/data'


@dataclasses.dataclass(frozen=True)
class DatasetSpec:
    name: str  # e.g. 'pointmaze-medium-navigate-v0'
    env_name: str  # the gymnasium id, e.g. 'pointmaze-medium-v0'
    family: str  # 'pointmaze' | 'antmaze' | 'manipspace'
    kind: str  # 'navigate' | 'stitch' | 'play'
    episodes: int  # train episodes at full size
    episode_steps: int  # steps per episode (the env's max_episode_steps during collection)
    noise: float  # action noise of the oracle
    eval_max_steps: int  # OGBench evaluation time limit

    @property
    def val_episodes(self):
        return self.episodes // 10


def _maze_specs(agent='point', noise=0.5):
    specs = []
    for maze in ['medium', 'large', 'giant', 'teleport']:
        for kind in ['navigate', 'stitch']:
            if kind == 'stitch':
                episodes, steps = 5000, 201
            elif maze == 'giant':
                episodes, steps = 500, 2001
            else:
                episodes, steps = 1000, 1001
            specs.append(
                DatasetSpec(
                    name=f'{agent}maze-{maze}-{kind}-v0',
                    env_name=f'{agent}maze-{maze}-v0',
                    family=f'{agent}maze',
                    kind=kind,
                    episodes=episodes,
                    episode_steps=steps,
                    noise=noise,
                    eval_max_steps=1000,
                )
            )
    return specs


def _manip_specs():
    # (dataset stem, train episodes, evaluation limit)
    table = [
        ('cube-single', 1000, 200),
        ('cube-double', 1000, 500),
        ('cube-triple', 3000, 1000),
        ('cube-quadruple', 5000, 1000),
        ('scene', 1000, 750),
        ('puzzle-3x3', 1000, 500),
        ('puzzle-4x4', 1000, 500),
        ('puzzle-4x5', 3000, 1000),
        ('puzzle-4x6', 5000, 1000),
    ]
    return [
        DatasetSpec(
            name=f'{stem}-play-v0',
            env_name=f'{stem}-v0',
            family='manipspace',
            kind='play',
            episodes=episodes,
            episode_steps=1001,
            noise=0.1,
            eval_max_steps=limit,
        )
        for stem, episodes, limit in table
    ]


# AntMaze: the same goals and episode sizes as PointMaze, actions from the SAC ant expert with noise 0.2.
DATASETS = {spec.name: spec for spec in _maze_specs() + _maze_specs('ant', 0.2) + _manip_specs()}

# Families whose actions come from a trained expert (`mcplanner expert train`), not a scripted oracle.
EXPERT_FAMILIES = {'antmaze': 'ant'}
MAZE_FAMILIES = ('pointmaze', 'antmaze')  # locomaze envs: the first two state dimensions are xy in a maze


def has_maze(name):
    """Whether dataset `name`'s states begin with the agent's xy in a maze (a locomaze family)."""
    return get_spec(name).family in MAZE_FAMILIES


def position_dims(name):
    """The state dimensions that say where the agent is, for distances between states: 2 (the xy) in a maze,
    None (every dimension) elsewhere."""
    return 2 if has_maze(name) else None


def get_spec(name):
    """The spec of a dataset name; a clear error listing the supported names otherwise."""
    if name in DATASETS:
        return DATASETS[name]
    raise UserError(f'unknown dataset {name!r}. Supported: {", ".join(sorted(DATASETS))}')


def dataset_dir(path=None):
    """The OGBench dataset dir: the argument, else $OGBENCH_DATA_DIR, else ~/.ogbench/data."""
    return os.path.expanduser(path or os.environ.get('OGBENCH_DATA_DIR') or DEFAULT_DATASET_DIR)


def dataset_paths(name, directory=None):
    base = os.path.join(dataset_dir(directory), name)
    return f'{base}.npz', f'{base}-val.npz'
