"""A pretrained model as one `.npz` file: the weights and `F_s` to run `adapt`, nothing to resume.

`jaxvo demo` ships its model this way (a few hundred kB), and `jaxvo adapt --ckpt FILE.npz`
reads it like a run directory. The file holds

    __record__                 the run's config record (JSON, as in RUN_DIR/config.json), step
                               and `format_version` (`FORMAT_VERSION`; files without it are version 1)
    params/<key path>          each parameter array, keyed by `jax.tree_util.keystr`
    source_stats/<key path>    each `F_s` array

Loading rebuilds the tree from the config's abstract network, so a file whose arrays do not
match the config (missing, extra, wrong shape) is an error naming the key. Every way a file can
be unusable (not a zip, truncated, damaged, a record this jaxvo cannot read, a newer format) is
one `ValueError` line naming the file and the problem.
"""

from __future__ import annotations

import io
import json
import zipfile
import zlib
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from jaxvo.atomic import write_atomic
from jaxvo.config import from_dict
from jaxvo.train import state as state_lib

RECORD = "__record__"
FORMAT_VERSION = 1  # bump when a change makes files unreadable by older jaxvo
_UNREADABLE = (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile, zlib.error)


def _flat(prefix: str, tree) -> dict[str, np.ndarray]:
    leaves, _ = jax.tree_util.tree_flatten_with_path(tree)
    return {f"{prefix}/{jax.tree_util.keystr(path)}": np.asarray(x) for path, x in leaves}


def save(path, pre, record: dict) -> Path:
    """Writes `pre` (a `checkpoint.Pretrained`) to `path` atomically (temporary file, rename).

    Args:
        path: destination `.npz`.
        pre: the pretrained model.
        record: its config record (`checkpoint.record` / RUN_DIR/config.json).
    """
    path = Path(path)
    arrays = {**_flat("params", pre.params), **_flat("source_stats", pre.source_stats)}
    meta = json.dumps({**record, "step": int(pre.step), "format_version": FORMAT_VERSION}, sort_keys=True)
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays, **{RECORD: np.frombuffer(meta.encode(), np.uint8)})
    return write_atomic(path, buf.getvalue())


def load(path):
    """Reads a file written by `save` -> `checkpoint.Pretrained`.

    Raises:
        FileNotFoundError: no such file.
        ValueError: naming the file and what is wrong: not a (complete) `.npz`, no or an
            unreadable record, a newer format version, a config this jaxvo cannot build, or an
            array that is missing, unexpected or misshapen for the config's network.
    """
    from jaxvo.train.checkpoint import Pretrained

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
        raise ValueError(f"{path}: no {RECORD} entry: not written by jaxvo.train.export.save")
    rec, cfg = _read_record(path, arrays.pop(RECORD))
    try:
        graphdef, target = state_lib.abstract(cfg)
    except ValueError as e:
        raise ValueError(f"{path}: its config does not build a network ({e})") from None

    def rebuild(prefix: str, tree):
        leaves, treedef = jax.tree_util.tree_flatten_with_path(tree)
        out = []
        for p, spec in leaves:
            key = f"{prefix}/{jax.tree_util.keystr(p)}"
            if key not in arrays:
                raise ValueError(f"{path}: missing array {key!r} for the config's network")
            a = arrays.pop(key)
            if a.shape != spec.shape:
                raise ValueError(f"{path}: {key!r} has shape {a.shape}, the config's network expects {spec.shape} "
                                 "(arrays from another config?)")
            out.append(jnp.asarray(a, spec.dtype))
        return jax.tree_util.tree_unflatten(treedef, out)

    params = rebuild("params", target.params)
    stats = rebuild("source_stats", target.source_stats)
    if arrays:
        raise ValueError(f"{path}: arrays the config's network does not have: {', '.join(sorted(arrays)[:5])}")
    return Pretrained(cfg, graphdef, params, stats, int(rec.get("step", 0))), rec


def _read_record(path: Path, raw: np.ndarray):
    """The record of a model file and its config; ValueError naming the file when unusable."""
    import jaxvo

    try:
        rec = json.loads(raw.tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: its {RECORD} entry is not valid JSON ({e}); damaged file?") from None
    if not isinstance(rec, dict) or "config" not in rec:
        raise ValueError(f"{path}: its {RECORD} entry has no config; not written by jaxvo.train.export.save")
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
