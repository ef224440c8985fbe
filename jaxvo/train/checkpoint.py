"""Checkpoints: one small wrapper around Orbax's `CheckpointManager`.

A run directory holds

    RUN_DIR/config.json          the run's config (`config.to_dict`), jaxvo version and data
    RUN_DIR/<step>/state/        TrainState: params, opt_state, source_stats, step, key
    RUN_DIR/<step>/config/       the same config record, so a step directory stands alone
    RUN_DIR/metrics.jsonl        (written by `train.logging`)

Saves are atomic: Orbax writes `<step>.orbax-checkpoint-tmp-*` and renames it to `<step>` on
commit, so a killed run leaves at most a temporary directory that is never read back.
Saves are synchronous because the step donates the state's buffers right after a save.
Restores go through `args.StandardRestore` against a `jax.eval_shape` abstract state, so the
tree structure, shapes and dtypes of a checkpoint are checked against the config's network.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, NamedTuple

import jax
import orbax.checkpoint as ocp

import jaxvo
from jaxvo.atomic import write_atomic
from jaxvo.config import Config, from_dict, to_dict
from jaxvo.train import state as state_lib
from jaxvo.train.state import TrainState

CONFIG_FILE = "config.json"
# Fields that may change between a run and its resumption.
RESUMABLE_FIELDS = ("name", "train.steps", "train.checkpoint_every", "train.val_every", "train.val_seq",
                    "train.val_frames")


def record(cfg: Config, data: dict | None = None) -> dict:
    """The JSON record of a run: config, jaxvo version and the data it trains on."""
    return {"config": to_dict(cfg), "jaxvo_version": jaxvo.__version__, "data": data or {}}


def write_record(run_dir, rec: dict) -> None:
    """Writes `RUN_DIR/config.json` atomically (temporary file, then rename)."""
    write_atomic(Path(run_dir) / CONFIG_FILE, json.dumps(rec, indent=2, sort_keys=True) + "\n")


def read_record(run_dir) -> dict | None:
    """`RUN_DIR/config.json` as a dict, or None when there is none."""
    path = Path(run_dir) / CONFIG_FILE
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON ({e})") from None


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = tuple(v) if isinstance(v, list) else v
    return out


def _with_defaults(config: dict) -> dict:
    """A saved config with the fields added to jaxvo since it was written set to their defaults
    (so a run made before a new field existed still resumes); unreadable ones are left as saved."""
    try:
        return to_dict(from_dict(config))
    except (KeyError, TypeError):
        return config


def differences(saved: dict, requested: dict, ignore=RESUMABLE_FIELDS) -> list[str]:
    """`field: saved -> requested` lines for every differing field of two records' configs+data."""
    a = _flat({"config": _with_defaults(saved.get("config", {})), "data": saved.get("data", {})})
    b = _flat({"config": requested.get("config", {}), "data": requested.get("data", {})})
    skip = {f"config.{f}" for f in ignore}
    keys = sorted((set(a) | set(b)) - skip)
    return [f"{k.removeprefix('config.')}: {a.get(k, '<missing>')!r} (run) != {b.get(k, '<missing>')!r} (requested)"
            for k in keys if a.get(k, "<missing>") != b.get(k, "<missing>")]


def check_compatible(run_dir, rec: dict) -> None:
    """Raises ValueError naming the differing fields when `RUN_DIR/config.json` differs from `rec`."""
    saved = read_record(run_dir)
    if saved is None:
        return
    diff = differences(saved, rec)
    if diff:
        raise ValueError(f"{Path(run_dir) / CONFIG_FILE}: the run was made with a different config; "
                         f"use another --out or the same settings ({'; '.join(diff)})")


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


class Pretrained(NamedTuple):
    """What `jaxvo adapt` needs from a pretraining run.

    Attributes:
        cfg: the run's config.
        graphdef: network structure, rebuilt from `cfg.model` (graphdefs are not saved).
        params: parameters (plain nested dict of arrays).
        source_stats: `{layer: FeatureStats(mean (), var ())}`, the collected `F_s`.
        step: the training step of the checkpoint.
    """

    cfg: Config
    graphdef: Any
    params: dict
    source_stats: dict
    step: int


def load_pretrained(run_dir, *, step: int | None = None, sharding=None) -> Pretrained:
    """Loads the latest (or the given) checkpoint of a pretraining run.

    Args:
        run_dir: a run directory written by `jaxvo pretrain`, or a `.npz` model file written by
            `jaxvo.train.export.save` (then `step` is ignored; any file is read as one, so a
            damaged or misnamed file gets the model file's errors).
        step: checkpoint step; None for the latest.
        sharding: sharding of the restored arrays (default: the first device).

    Raises:
        FileNotFoundError: the directory or its checkpoints do not exist.
        ValueError: the run's config cannot be read by this jaxvo or does not match its checkpoint.
    """
    run_dir = Path(run_dir)
    if run_dir.suffix == ".npz" or run_dir.is_file():  # a file is never a run directory
        from jaxvo.train import export

        return export.load(run_dir)[0]
    if not run_dir.is_dir():
        raise FileNotFoundError(f"{run_dir}: no such run directory")
    mngr = manager(run_dir, max_to_keep=None, create=False)
    try:
        step = mngr.latest_step() if step is None else step
        if step is None:
            raise FileNotFoundError(f"{run_dir}: no checkpoint found (a run directory of `jaxvo pretrain`)")
        rec = mngr.restore(step, args=ocp.args.Composite(config=ocp.args.JsonRestore()))["config"]
        try:
            cfg = from_dict(rec["config"])
        except (KeyError, TypeError) as e:
            raise ValueError(f"{run_dir}/{step}: config written by jaxvo {rec.get('jaxvo_version', '?')} "
                             f"is incompatible with jaxvo {jaxvo.__version__} ({type(e).__name__}: {e})") from None
        graphdef, target = state_lib.abstract(cfg)
        st = restore(mngr, target, step=step, sharding=sharding)
    finally:
        mngr.close()
    return Pretrained(cfg, graphdef, st.params, st.source_stats, int(st.step))
