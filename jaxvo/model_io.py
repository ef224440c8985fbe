"""Load and save a pretrained model: parameters, source statistics `F_s` and config.

A model comes from one of two places, and `load` reads both:

    RUN_DIR/                   a `jaxvo pretrain` run: Orbax steps `RUN_DIR/<step>/{state,config}`
                               (train/checkpoint.py); only params, source_stats and step are read
    FILE.npz                   one file written by `save` (what `jaxvo demo` ships)
    pretrained:NAME.npz        the file NAME.npz shipped in the package (`jaxvo/pretrained/`),
                               wherever jaxvo is installed and whatever the working directory

The `.npz` file holds

    __record__                 the run record (jaxvo/records.py) plus `step` and `format_version`
                               (`FORMAT_VERSION`; files without it are version 1)
    params/<key path>          each parameter array, keyed by `jax.tree_util.keystr`
    source_stats/<key path>    each `F_s` array

Shapes come from `jax.eval_shape(model.init)` of the record's config, so nothing here needs
the pretraining optimiser, and an array that does not fit the config (missing, extra, wrong
shape) is an error naming the key. Every way a file can be unusable (not a zip, truncated,
damaged, a record this jaxvo cannot read, a newer format) is one `ValueError` line naming the
file and the problem.
"""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile
import zlib
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

import jaxvo
from jaxvo import records
from jaxvo.atomic import write_atomic
from jaxvo.config import AdaptConfig, Config, from_dict, to_dict
from jaxvo.nets import model

RECORD = "__record__"
PRETRAINED = "pretrained:"  # prefix of a file shipped in jaxvo/pretrained/
FORMAT_VERSION = 1  # bump when a change makes files unreadable by older jaxvo
_UNREADABLE = (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile, zlib.error)


class Pretrained(NamedTuple):
    """What `jaxvo adapt` needs from a pretrained model.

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


def abstract(cfg: Config) -> tuple[Any, dict, dict]:
    """`(graphdef, params, source_stats)` of `cfg.model`, arrays as `jax.ShapeDtypeStruct`."""
    graphdefs = []

    def build():
        graphdef, params, stats = model.init(jax.random.PRNGKey(0), cfg.model)
        graphdefs.append(graphdef)  # static structure, free of tracers
        return params, stats

    params, stats = jax.eval_shape(build)
    return graphdefs[0], params, stats


def resolve(path) -> Path:
    """The path of a model: `pretrained:NAME` is the package's `jaxvo/pretrained/NAME`; any
    other path is itself.

    Raises:
        FileNotFoundError: `pretrained:NAME` names no file shipped in the package (lists them).
    """
    text = str(path)
    if not text.startswith(PRETRAINED):
        return Path(path)
    from importlib import resources

    folder = Path(str(resources.files("jaxvo") / "pretrained"))
    found = folder / text[len(PRETRAINED):]
    if not found.is_file():
        shipped = ", ".join(sorted(f"{PRETRAINED}{f.name}" for f in folder.glob("*.npz")))
        raise FileNotFoundError(f"{text}: no such model shipped in {folder} (shipped: {shipped})")
    return found


def load(path, *, step: int | None = None, sharding=None) -> Pretrained:
    """Loads a model from a run directory (latest or the given step) or a `.npz` file.

    Args:
        path: a run directory written by `jaxvo pretrain`, or a file written by `save` (then
            `step` is ignored; any file is read as one, so a damaged or misnamed file gets the
            model file's errors), or `pretrained:NAME.npz` (`resolve`).
        step: checkpoint step of a run directory; None for the latest.
        sharding: sharding of the restored arrays (default: the first device).

    Raises:
        FileNotFoundError: the directory, file or checkpoints do not exist.
        ValueError: the config cannot be read by this jaxvo or does not match the arrays.
    """
    path = resolve(path)
    if path.suffix == ".npz" or path.is_file():  # a file is never a run directory
        return load_file(path)[0]
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such run directory")
    return _load_run(path, step, sharding or jax.sharding.SingleDeviceSharding(jax.devices()[0]))


def _load_run(run_dir: Path, step: int | None, sharding) -> Pretrained:
    import orbax.checkpoint as ocp

    options = ocp.CheckpointManagerOptions(create=False, enable_async_checkpointing=False)
    mngr = ocp.CheckpointManager(run_dir.absolute(), options=options, item_names=("state", "config"))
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
        graphdef, params, stats = abstract(cfg)
        item = {"params": params, "source_stats": stats, "step": jax.ShapeDtypeStruct((), jnp.int32)}
        item = jax.tree.map(lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype, sharding=sharding), item)
        restore = ocp.args.PyTreeRestore(item=item, restore_args=ocp.checkpoint_utils.construct_restore_args(item),
                                         partial_restore=True)
        try:
            st = mngr.restore(step, args=ocp.args.Composite(state=restore))["state"]
        except (ValueError, KeyError, TypeError) as e:
            raise ValueError(f"{run_dir}/{step}: checkpoint does not match the config's network "
                             f"({type(e).__name__}: {str(e).splitlines()[0][:300]})") from None
    finally:
        mngr.close()
    return Pretrained(cfg, graphdef, st["params"], st["source_stats"], int(st["step"]))


def _flat(prefix: str, tree) -> dict[str, np.ndarray]:
    leaves, _ = jax.tree_util.tree_flatten_with_path(tree)
    return {f"{prefix}/{jax.tree_util.keystr(path)}": np.asarray(x) for path, x in leaves}


def save(path, pre: Pretrained, record: dict) -> Path:
    """Writes `pre` to the `.npz` file `path` atomically (temporary file, rename).

    Args:
        path: destination `.npz`.
        pre: the pretrained model.
        record: its run record (`records.record` / RUN_DIR/config.json).
    """
    path = Path(path)
    arrays = {**_flat("params", pre.params), **_flat("source_stats", pre.source_stats)}
    meta = json.dumps({**record, "step": int(pre.step), "format_version": FORMAT_VERSION}, sort_keys=True)
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays, **{RECORD: np.frombuffer(meta.encode(), np.uint8)})
    return write_atomic(path, buf.getvalue())


# Settings of the program, not of the function: the same values and gradients either way
# (tests/nets/test_remat.py), so a model may be rebased across them.
PROGRAM_FIELDS = ("model.remat", "model.lstm_unroll")
# The loss's resolution around a network of fixed size (`model.input_downsample`): the windows
# are `height x width` and the networks see them at `height / f x width / f`. A rebase may move
# the loss to another size as long as the networks' own size stays, and the file then keeps the
# size its pretraining saw under `pretrained_size`.
LOSS_SIZE_FIELDS = ("model.height", "model.width", "model.input_downsample")


def rebase(src, cfg: Config, dest) -> Path:
    """Writes the model file `src` again as `dest`, under a config that differs only in run-time settings.

    The weights, source statistics and step are kept. `cfg` may differ from the file's config in
    its name and in `adapt.*`, in `meta.inner_lr` when the model was pretrained on the loss
    alone (`train.objective="naive"` never reads alpha), in `PROGRAM_FIELDS`, which change
    how the network is computed, not what, and in `LOSS_SIZE_FIELDS` where the networks' own
    size (`ModelConfig.network_size`) stays: then the record keeps `pretrained_size`, the
    height, width and factor pretraining saw. Anything else would describe a pretraining the weights did not have.

    Raises:
        ValueError: naming `src` and the fields that differ but may not.
    """
    pre, rec = load_file(src)
    run_time = ["name", *PROGRAM_FIELDS] + [f"adapt.{f.name}" for f in dataclasses.fields(AdaptConfig)]
    if pre.cfg.train.objective == "naive":
        run_time.append("meta.inner_lr")
    new_rec = {k: v for k, v in rec.items() if k not in ("step", "format_version")}  # save writes its own
    new_rec["config"] = to_dict(cfg)
    old_m, new_m = pre.cfg.model, cfg.model
    if new_m.network_size == old_m.network_size:
        run_time += LOSS_SIZE_FIELDS
        if (new_m.height, new_m.width) != (old_m.height, old_m.width):
            new_rec.setdefault("pretrained_size", {"height": old_m.height, "width": old_m.width,
                                                   "input_downsample": old_m.input_downsample})
    diff = records.differences(rec, new_rec, ignore=run_time)
    if diff:
        raise ValueError(f"{src}: the new config changes what pretraining read ({'; '.join(diff)}); "
                         f"only {', '.join(run_time)} may differ")
    return save(dest, pre._replace(cfg=cfg), new_rec)


def load_file(path) -> tuple[Pretrained, dict]:
    """Reads a file written by `save` -> `(Pretrained, record)`.

    Raises:
        FileNotFoundError: no such file.
        ValueError: naming the file and what is wrong: not a (complete) `.npz`, no or an
            unreadable record, a newer format version, a config this jaxvo cannot build, or an
            array that is missing, unexpected or misshapen for the config's network.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such model file")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except _UNREADABLE as e:
        why = str(e).splitlines()[0][:200] if str(e) else type(e).__name__
        raise ValueError(f"{path}: not a jaxvo model file, or truncated or damaged ({why})") from None
    if RECORD not in arrays:
        raise ValueError(f"{path}: no {RECORD} entry: not written by jaxvo.model_io.save")
    rec, cfg = _read_record(path, arrays.pop(RECORD))
    try:
        graphdef, params_shape, stats_shape = abstract(cfg)
    except ValueError as e:
        raise ValueError(f"{path}: its config does not build a network ({e})") from None

    params, stats = _fit(arrays, (params_shape, stats_shape), str(path))
    return Pretrained(cfg, graphdef, params, stats, int(rec.get("step", 0))), rec


def refit(pre: Pretrained, shapes, where: str) -> tuple[dict, dict]:
    """`pre`'s parameters and `F_s` as the arrays of `shapes` `(params, source_stats)` (another
    config's network, e.g. at another resolution), checked as `load_file` checks a file's arrays.

    Raises:
        ValueError: naming `where` and the first array that is missing, misshapen or extra.
    """
    return _fit({**_flat("params", pre.params), **_flat("source_stats", pre.source_stats)}, shapes, where)


def _fit(arrays: dict[str, np.ndarray], shapes, where: str) -> tuple[dict, dict]:
    """`(params, source_stats)` from `arrays` keyed as `save` writes them, with the structure,
    shapes and dtypes of `shapes` `(params, source_stats)`; ValueError naming `where` otherwise."""
    arrays = dict(arrays)

    def rebuild(prefix: str, tree):
        leaves, treedef = jax.tree_util.tree_flatten_with_path(tree)
        out = []
        for p, spec in leaves:
            key = f"{prefix}/{jax.tree_util.keystr(p)}"
            if key not in arrays:
                raise ValueError(f"{where}: missing array {key!r} for the config's network")
            a = arrays.pop(key)
            if a.shape != spec.shape:
                raise ValueError(f"{where}: {key!r} has shape {a.shape}, the config's network expects {spec.shape} "
                                 "(arrays from another config?)")
            out.append(jnp.asarray(a, spec.dtype))
        return jax.tree_util.tree_unflatten(treedef, out)

    params, stats = rebuild("params", shapes[0]), rebuild("source_stats", shapes[1])
    if arrays:
        raise ValueError(f"{where}: arrays the config's network does not have: {', '.join(sorted(arrays)[:5])}")
    return params, stats


def _read_record(path: Path, raw: np.ndarray):
    """The record of a model file and its config; ValueError naming the file when unusable."""
    try:
        rec = json.loads(raw.tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: its {RECORD} entry is not valid JSON ({e}); damaged file?") from None
    if not isinstance(rec, dict) or "config" not in rec:
        raise ValueError(f"{path}: its {RECORD} entry has no config; not written by jaxvo.model_io.save")
    version = rec.get("format_version", 1)
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise ValueError(f"{path}: model format version {version!r} (written by jaxvo {rec.get('jaxvo_version', '?')}); "
                         f"this jaxvo {jaxvo.__version__} reads versions up to {FORMAT_VERSION}: upgrade jaxvo")
    try:
        cfg = from_dict(rec["config"])
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{path}: config written by jaxvo {rec.get('jaxvo_version', '?')} is not readable by "
                         f"jaxvo {jaxvo.__version__} ({type(e).__name__}: {e})") from None
    return rec, cfg
