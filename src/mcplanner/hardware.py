"""A one-line description of the machine, stored beside every measured number."""

import os
import platform
import shlex
import sys


def describe():
    cpu = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo') as f:
            for line in f:
                if line.startswith('model name'):
                    cpu = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        import jax

        backend = jax.default_backend()
    except Exception:  # jax missing or broken: still describe the CPU
        backend = 'unknown'
    return f'{cpu}, {len(os.sched_getaffinity(0))} cores, jax backend {backend}'


def provenance(argv=None):
    """The machine and the exact command line, the two fields every benchmark's JSON carries."""
    argv = sys.argv if argv is None else argv
    return {'hardware': describe(), 'command': shlex.join(['python', os.path.relpath(argv[0]), *argv[1:]])}
