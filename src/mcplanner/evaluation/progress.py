"""The finished episodes of an evaluation in progress, kept on disk so that a killed evaluation resumes with them.

One .npz per (run, checkpoint step, planning settings, tasks, episodes, seed, controller), rewritten atomically
at most every `every_s` seconds and at the end; the evaluation deletes it once its results are written. A resumed
evaluation runs only the episodes not in it: they have the starts and goals of the uninterrupted run (every env
is reset in the same order), but an env's latent draws depend on its row in the batch, and the rows move up once
finished envs leave: their outcomes are fresh samples of the same episodes rather than copies.
"""

import hashlib
import json
import os
import time

import numpy as np

from mcplanner.errors import UserError
from mcplanner.storage import write_npz


def key_of(**identity):
    """A short name for what the episodes depend on (JSON-serializable values)."""
    text = json.dumps(identity, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class EpisodeStore:
    """{env index: record} of the finished episodes, loaded from `path` when it exists (records as the closed
    loop's _Batch.episode makes them: success, length, path and the first decision's arrays)."""

    def __init__(self, path, every_s=30.0):
        self.path, self.every_s = path, every_s
        self.episodes = self._load()
        self._written = time.monotonic()

    def _load(self):
        if not os.path.exists(self.path):
            return {}
        out = {}
        try:
            with np.load(self.path) as z:
                for name in z.files:
                    index, _, field = name.partition('/')
                    out.setdefault(int(index), {})[field] = z[name]
        except (OSError, ValueError) as e:
            raise UserError(
                f'{self.path} is unreadable ({e}); delete it to run the evaluation from its first episode'
            ) from e
        for ep in out.values():
            ep['success'], ep['length'] = bool(ep['success']), int(ep['length'])
        return out

    def add(self, records):
        """records: {env index: record}; flushed when `every_s` has passed since the last write."""
        self.episodes.update(records)
        if time.monotonic() - self._written >= self.every_s:
            self.flush()

    def flush(self):
        arrays = {f'{i}/{k}': np.asarray(v) for i, ep in self.episodes.items() for k, v in ep.items()}
        write_npz(self.path, **arrays)
        self._written = time.monotonic()
