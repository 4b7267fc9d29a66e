"""Orbax checkpoints of the whole training state (params, EMA, optimizer, step, RNG, critic) plus a JSON record
(config, normalizer, preconditioning stats). Orbax writes into a temporary folder and renames it, so a killed
save leaves the previous checkpoints intact; the last `keep` are kept."""

import os

import jax
import orbax.checkpoint as ocp


def manager(directory, keep=3, read_only=False):
    options = ocp.CheckpointManagerOptions(
        max_to_keep=keep, create=not read_only, enable_async_checkpointing=False, read_only=read_only
    )
    return ocp.CheckpointManager(os.path.abspath(directory), options=options)


def save(mngr, step, state, record):
    mngr.save(int(step), args=ocp.args.Composite(state=ocp.args.StandardSave(state), record=ocp.args.JsonSave(record)))
    mngr.wait_until_finished()


def restore(mngr, like_state, step=None):
    """Restores into the structure of `like_state`; returns (state, record, step)."""
    step = mngr.latest_step() if step is None else step
    abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, like_state)
    out = mngr.restore(
        step, args=ocp.args.Composite(state=ocp.args.StandardRestore(abstract), record=ocp.args.JsonRestore())
    )
    return out['state'], out['record'], step


def restore_record(mngr, step=None):
    step = mngr.latest_step() if step is None else step
    return mngr.restore(step, args=ocp.args.Composite(record=ocp.args.JsonRestore()))['record'], step
