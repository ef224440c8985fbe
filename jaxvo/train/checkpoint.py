"""Pretraining checkpoints: one small wrapper around Orbax's `CheckpointManager`.

A run directory holds

    RUN_DIR/config.json          the run record (jaxvo/records.py): config, jaxvo version, data
    RUN_DIR/<step>/state/        TrainState: params, opt_state, source_stats, step, key
    RUN_DIR/<step>/config/       the same config record, so a step directory stands alone
    RUN_DIR/metrics.jsonl        (written by `train.logging`)

Saves are atomic: Orbax writes `<step>.orbax-checkpoint-tmp-*` and renames it to `<step>` on
commit, so a killed run leaves at most a temporary directory that is never read back.
Saves are synchronous because the step donates the state's buffers right after a save.
Restores go through `args.StandardRestore` against a `jax.eval_shape` abstract state, so the
tree structure, shapes and dtypes of a checkpoint are checked against the config's network.
Reading a model for `jaxvo adapt` (params and F_s only, no optimiser) is `jaxvo.model_io.load`.
"""

from __future__ import annotations

from pathlib import Path

import jax
import orbax.checkpoint as ocp

from jaxvo.train.state import TrainState


def manager(run_dir, *, max_to_keep: int | None = 3, create: bool = True) -> ocp.CheckpointManager:
    """The Orbax manager of a run directory (items `state` and `config`; synchronous saves)."""
    options = ocp.CheckpointManagerOptions(max_to_keep=max_to_keep, create=create, enable_async_checkpointing=False)
    return ocp.CheckpointManager(Path(run_dir).absolute(), options=options, item_names=("state", "config"))


def save(mngr: ocp.CheckpointManager, state: TrainState, rec: dict) -> None:
    """Saves `state` at step `int(state.step)` with the run record (atomic; overwrites nothing)."""
    step = int(state.step)
    if step in mngr.all_steps():
        return
    mngr.save(step, args=ocp.args.Composite(state=ocp.args.StandardSave(state._asdict()),
                                            config=ocp.args.JsonSave(rec)))
    mngr.wait_until_finished()


def _with_sharding(tree, sharding):
    return jax.tree.map(lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=sharding), tree)


def restore(mngr: ocp.CheckpointManager, target: TrainState, *, step: int | None = None, sharding=None) -> TrainState:
    """The TrainState at `step` (default latest), restored against the abstract `target`.

    Args:
        mngr: from `manager`.
        target: abstract state (`state.abstract(cfg)[1]`) fixing structure, shapes and dtypes.
        step: checkpoint step; None for the latest.
        sharding: sharding of every restored array (default: replicated on the first device).

    Raises:
        FileNotFoundError: no checkpoint in the directory.
        ValueError: the checkpoint does not match `target` (another network or optimizer).
    """
    step = mngr.latest_step() if step is None else step
    if step is None:
        raise FileNotFoundError(f"{mngr.directory}: no checkpoint found (a run directory of `jaxvo pretrain`)")
    sharding = sharding or jax.sharding.SingleDeviceSharding(jax.devices()[0])
    abstract = _with_sharding(target._asdict(), sharding)
    try:
        out = mngr.restore(step, args=ocp.args.Composite(state=ocp.args.StandardRestore(abstract)))
    except (ValueError, KeyError, TypeError) as e:
        raise ValueError(f"{mngr.directory}/{step}: checkpoint does not match the config's network "
                         f"and optimizer ({type(e).__name__}: {str(e).splitlines()[0][:300]})") from None
    return TrainState(**out["state"])
