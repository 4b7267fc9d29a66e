"""JAX's persistent compilation cache, on for every `mcplanner` command.

A fresh process compiles the GCTM update, the validation losses and the planner again (the `tiny` update alone
takes ~35 s on 2 CPU cores). With the cache, a second command with the same config and shapes loads the
executables from disk. The key covers the program, the JAX version, the backend and the XLA flags, so a stale
entry is never used. MCPLANNER_COMPILE_CACHE names the folder; `off` turns the cache off."""

import os

ENV = 'MCPLANNER_COMPILE_CACHE'
DEFAULT = os.path.join(os.path.expanduser('~'), '.cache', 'mcplanner', 'jax')
MIN_COMPILE_S = 0.1  # smaller programs compile faster than a disk read is worth


def folder():
    """The cache folder this process uses, or None when MCPLANNER_COMPILE_CACHE is `off`."""
    path = os.environ.get(ENV, DEFAULT)
    return None if path.strip().lower() in ('', 'off', '0', 'false') else path


def enable():
    """Point JAX at the cache folder (before the first compilation); returns the folder or None."""
    path = folder()
    if path is None:
        return None
    import jax

    jax.config.update('jax_compilation_cache_dir', path)
    jax.config.update('jax_persistent_cache_min_compile_time_secs', MIN_COMPILE_S)
    jax.config.update('jax_persistent_cache_min_entry_size_bytes', 0)
    return path
