"""Atomic file writes: a killed process never leaves a half-written file under the final name."""

import contextlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from mcplanner.errors import UserError


def _umask():
    # Reading the umask sets it, so it is set straight back; meanwhile another thread's new file is private.
    mask = os.umask(0o077)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path):
    """Yields a temporary path beside `path`; on success it is renamed onto `path`, on failure removed.

    The temporary name ends in `.partial` so that no loader (OGBench looks for exact `NAME.npz`) picks it up.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f'.{path.name}.', suffix='.partial', dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp makes the file private (0600); the final file gets the mode open() would give it.
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def write_json(path, obj):
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True) + '\n')


def read_json(path):
    """The JSON object in `path`, or None when it does not exist; an unreadable file is a UserError."""
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as e:
        raise UserError(f'{path} is unreadable ({e}); delete it and rerun the command') from e


def write_text(path, text):
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_npz(path, **arrays):
    with atomic_path(path) as tmp:
        with open(tmp, 'wb') as f:
            np.savez(f, **arrays)


def read_npz(path, keys):
    """The named arrays of an .npz file, or None when it does not exist; an unreadable file is a UserError."""
    if not os.path.exists(path):
        return None
    try:
        with np.load(path) as z:
            return [np.asarray(z[k]) for k in keys]
    except (OSError, KeyError, ValueError) as e:
        raise UserError(f'{path} is unreadable ({e}); delete it and rerun the command to draw it again') from e
