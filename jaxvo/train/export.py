"""A pretrained model as one `.npz` file: the weights and `F_s` to run `adapt`, nothing to resume.

`jaxvo demo` ships its model this way (a few hundred kB), and `jaxvo adapt --ckpt FILE.npz`
reads it like a run directory. The file holds

    __record__                 the run's config record (JSON, as in RUN_DIR/config.json) and step
    params/<key path>          each parameter array, keyed by `jax.tree_util.keystr`
    source_stats/<key path>    each `F_s` array

Loading rebuilds the tree from the config's abstract network, so a file whose arrays do not
match the config (missing, extra, wrong shape) is an error naming the key.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from jaxvo.atomic import write_atomic
from jaxvo.config import from_dict
from jaxvo.train import state as state_lib

RECORD = "__record__"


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
    meta = json.dumps({**record, "step": int(pre.step)}, sort_keys=True)
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays, **{RECORD: np.frombuffer(meta.encode(), np.uint8)})
    return write_atomic(path, buf.getvalue())


def load(path):
    """Reads a file written by `save` -> `checkpoint.Pretrained`.

    Raises:
        FileNotFoundError: no such file.
        ValueError: naming the file and the key that is missing, unexpected or misshapen.
    """
    from jaxvo.train.checkpoint import Pretrained

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such model file")
    try:
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
    except (ValueError, OSError) as e:
        raise ValueError(f"{path}: not a jaxvo model file ({e})") from None
    if RECORD not in arrays:
        raise ValueError(f"{path}: no {RECORD} entry: not written by jaxvo.train.export.save")
    rec = json.loads(arrays.pop(RECORD).tobytes().decode())
    cfg = from_dict(rec["config"])
    graphdef, target = state_lib.abstract(cfg)

    def rebuild(prefix: str, tree):
        leaves, treedef = jax.tree_util.tree_flatten_with_path(tree)
        out = []
        for p, spec in leaves:
            key = f"{prefix}/{jax.tree_util.keystr(p)}"
            if key not in arrays:
                raise ValueError(f"{path}: missing array {key!r} for the config's network")
            a = arrays.pop(key)
            if a.shape != spec.shape:
                raise ValueError(f"{path}: {key!r} has shape {a.shape}, the config's network expects {spec.shape}")
            out.append(jnp.asarray(a, spec.dtype))
        return jax.tree_util.tree_unflatten(treedef, out)

    params = rebuild("params", target.params)
    stats = rebuild("source_stats", target.source_stats)
    if arrays:
        raise ValueError(f"{path}: arrays the config's network does not have: {', '.join(sorted(arrays)[:5])}")
    return Pretrained(cfg, graphdef, params, stats, int(rec.get("step", 0))), rec
