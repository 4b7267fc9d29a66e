"""The routing layer's per-run files (RUN/routing/*.npz): drawn from the run's training file on first use, with
the run's training seed, and kept, so that later evaluations and `mcplanner plan` calls need no dataset file and
see the same waypoints.

    waypoints_random.npz / waypoints_cover.npz   nodes.COUNT training states (routing.draw)
    step_pairs.npz                                states k steps apart in one episode (routing/step_scale.py)
    gambles.npz                                   the teleporter discs whose landings vary (routing/hazards.py)
    support.npz                                   the occupancy grid of the data's xy (routing/sight.py)
    graph_KEY.npz                                 the waypoint graph's shortest paths (routing/graph.py), one
                                                  per routing setting and critic (KEY hashes both)
"""

import hashlib
import json
import os

import jax
import numpy as np

from mcplanner import run_folder
from mcplanner.data import files
from mcplanner.data.registry import position_dims
from mcplanner.planners.routing import hazards, nodes, sight, step_scale
from mcplanner.storage import read_npz, write_npz


class RunFiles:
    """The routing files of one trained run (`trained`: training/components.TrainedModel)."""

    def __init__(self, trained):
        self.folder = run_folder.path(trained.workdir, run_folder.ROUTING)
        self.dataset, self.dataset_dir = trained.dataset, trained.dataset_dir
        self.seed = int(trained.config.train.seed)
        self._train = None

    def _data(self):
        if self._train is None:
            self._train, _ = files.load_pair(self.dataset, self.dataset_dir)
        return self._train['observations'], self._train['terminals']

    def _cached(self, name, keys, make):
        """The arrays `keys` of RUN/routing/name, made by make() -> dict and written first where missing."""
        path = os.path.join(self.folder, name)
        arrays = read_npz(path, keys)
        if arrays is None:
            made = make()
            os.makedirs(self.folder, exist_ok=True)
            write_npz(path, **made)
            arrays = [np.asarray(made[k]) for k in keys]
        return arrays

    def waypoints(self, count, draw):
        """The first `count` waypoints [count, obs] (raw units) of the run's draw `draw` ('random' | 'cover')."""

        def make():
            obs, _ = self._data()
            if draw == 'cover':
                return {'states': nodes.cover(obs, nodes.COUNT, self.seed, dims=position_dims(self.dataset))}
            return {'states': nodes.draw(obs, nodes.COUNT, self.seed)}

        (states,) = self._cached(f'waypoints_{draw}.npz', ['states'], make)
        return states[:count].astype(np.float32)

    def step_pairs(self):
        """(a, b, k): training states k steps apart in one episode (raw units)."""

        def make():
            a, b, k = step_scale.draw_pairs(*self._data(), seed=self.seed)
            return {'a': a, 'b': b, 'k': k}

        a, b, k = self._cached('step_pairs.npz', ['a', 'b', 'k'], make)
        return a.astype(np.float32), b.astype(np.float32), k.astype(np.int32)

    def gambles(self):
        """(centres [Z, 2], radii [Z]) of the data's gamble discs, without the margin."""

        def make():
            centres, radii = hazards.of(*self._data())
            return {'centres': centres, 'radii': radii}

        centres, radii = self._cached('gambles.npz', ['centres', 'radii'], make)
        return centres.astype(np.float32), radii.astype(np.float32)

    def support(self):
        """(occupied [nx, ny], origin [2], cell) of the data's xy."""

        def make():
            occupied, origin = sight.grid(self._data()[0])
            return {'occupied': occupied, 'origin': origin, 'cell': np.float32(sight.CELL)}

        occupied, origin, cell = self._cached('support.npz', ['occupied', 'origin', 'cell'], make)
        return occupied.astype(bool), origin.astype(np.float32), float(cell)

    def graph(self, rc, critic_params, make):
        """The waypoint graph's paths [W, W] for RoutingConfig `rc` and these critic params, computed by make()
        once and kept: it costs W^2 critic calls and W Dijkstra runs, and nothing it depends on changes."""
        critic = hashlib.sha256()
        for leaf in jax.tree.leaves(critic_params):
            critic.update(np.asarray(leaf).tobytes())
        setting = {k: rc.__dict__[k] for k in GRAPH_KEYS} | {'critic': critic.hexdigest()}
        key = hashlib.sha256(json.dumps(setting, sort_keys=True, default=str).encode()).hexdigest()[:16]
        (paths,) = self._cached(f'graph_{key}.npz', ['paths'], lambda: {'paths': make()})
        return paths.astype(np.float32)


GRAPH_KEYS = (
    'waypoints',
    'draw',
    'edge',
    'calibrate_steps',
    'avoid_jumps',
    'jump_margin',
    'line_of_sight',
    'sight_margin',
)
