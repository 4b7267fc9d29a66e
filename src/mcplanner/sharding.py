"""Data parallelism over a `jax.sharding` mesh: batches split along their batch axis, everything else replicated.

One mesh axis, 'batch'. Training puts each update's batch on the mesh split by rows and the training state
replicated; jit then partitions the update (XLA's SPMD partitioner inserts the reductions that the OT pairing
and the batch means need), so the losses equal one device's to float tolerance. Evaluation splits the envs'
rows of each decision the same way. With one device nothing is placed or split: the single-device path is the
plain one.

Several machines: start every process with `--coordinator HOST:PORT --num-processes N --process-id I` (or on a
cluster where `jax.distributed.initialize()` finds them itself, `--distributed`). Every process draws the same
global batch from the (seed, step) RNG and hands the mesh the rows of its own devices
(`jax.make_array_from_callback`), so no data moves between hosts.
"""

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from mcplanner.errors import UserError

AXIS = 'batch'


def initialize(coordinator=None, num_processes=None, process_id=None, auto=False):
    """jax.distributed.initialize for multi-host runs; does nothing unless a coordinator is given or `auto`."""
    if coordinator is None and not auto:
        return
    jax.distributed.initialize(coordinator_address=coordinator, num_processes=num_processes, process_id=process_id)


def make_mesh(devices=0):
    """A 1-D mesh over the first `devices` devices (0: all of them, across hosts after `initialize`)."""
    available = jax.devices()
    if devices < 0 or devices > len(available):
        raise UserError(
            f'--devices {devices}: this process sees {len(available)} {jax.default_backend()} device(s); pass a '
            'number from 1 to that, or 0 for all'
        )
    return Mesh(np.asarray(available[: devices or len(available)]), (AXIS,))


def check_divisible(size, mesh, what):
    if size % mesh.size:
        raise UserError(
            f'{what} {size} does not split over {mesh.size} devices; set it to a multiple of {mesh.size} '
            f'or pass --devices with a divisor of it'
        )


def replicate(tree, mesh):
    """Every leaf on every device of the mesh. With one device: committed to it, as a restored checkpoint's
    arrays are, so that a fresh state and a resumed one reuse one compiled program (an uncommitted and a
    committed argument compile twice)."""
    if mesh.size == 1:
        return jax.device_put(tree, mesh.devices.flat[0])
    return jax.device_put(tree, NamedSharding(mesh, PartitionSpec()))


def split(tree, mesh, axis=0):
    """Host arrays (the same global values on every process) -> global arrays split along `axis` over the mesh.
    Unchanged with one device."""
    if mesh.size == 1:
        return tree
    spec = PartitionSpec(*([None] * axis), AXIS)
    sharding = NamedSharding(mesh, spec)

    def place(x):
        x = np.asarray(x)
        return jax.make_array_from_callback(x.shape, sharding, lambda index: x[index])

    return jax.tree.map(place, tree)


def is_main_process():
    """True on the process that writes logs and summaries (the only one on a single host)."""
    return jax.process_index() == 0
