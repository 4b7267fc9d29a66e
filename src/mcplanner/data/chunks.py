"""The finished chunks of a dataset being generated: `.NAME.chunks/` beside the dataset files, one npz per chunk and
plan.json (what is being generated). A killed `mcplanner data make` leaves them; the next run with the same plan
collects only the chunks that are missing. The folder is removed once the dataset pair is written."""

import os
import shutil

import numpy as np

from mcplanner.data.registry import dataset_dir
from mcplanner.storage import read_json, write_json, write_npz

CHUNK_TRANSITIONS = 20_000  # ~1 minute of manipulation or AntMaze collection per chunk on one core


def chunk_sizes(total_episodes, episode_steps):
    """Episodes per chunk, in order: whole chunks of ~CHUNK_TRANSITIONS transitions, the last one shorter."""
    per = max(1, CHUNK_TRANSITIONS // episode_steps)
    return [min(per, total_episodes - first) for first in range(0, total_episodes, per)]


class ChunkFolder:
    """The chunk files of one dataset under one plan (a dict: seed, episodes, chunking, expert)."""

    def __init__(self, name, directory, plan):
        self.path = os.path.join(dataset_dir(directory), f'.{name}.chunks')
        self.plan = plan

    def open(self):
        """Creates the folder for this plan; chunks left by a different plan are removed (they would not fit).
        Returns how many chunks of this plan are already there."""
        if read_json(os.path.join(self.path, 'plan.json')) not in (None, self.plan):
            self.remove()
        os.makedirs(self.path, exist_ok=True)
        write_json(os.path.join(self.path, 'plan.json'), self.plan)
        return len(self.done())

    def file(self, index):
        return os.path.join(self.path, f'chunk_{index:05d}.npz')

    def done(self):
        """Indices of the chunks already written (each file is written atomically: present means complete)."""
        names = os.listdir(self.path) if os.path.isdir(self.path) else []
        return {int(n[6:11]) for n in names if n.startswith('chunk_') and n.endswith('.npz')}

    def save(self, index, arrays):
        write_npz(self.file(index), **arrays)

    def load_all(self, count):
        """The arrays of chunks 0..count-1 concatenated, key by key."""
        parts = []
        for index in range(count):
            with np.load(self.file(index)) as f:
                parts.append({k: f[k] for k in f.files})
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}

    def remove(self):
        shutil.rmtree(self.path, ignore_errors=True)
