"""Run records: the JSON that says which config, jaxvo version and data made a run or a model.

`RUN_DIR/config.json` of `jaxvo pretrain` and of `jaxvo adapt`, each Orbax step's `config`
item and a model file's `__record__` entry are all one record:

    {"config": config.to_dict(cfg), "jaxvo_version": "...", "data": {...}}

A run resumes only with the record it was made with (`check_compatible`), up to the fields a
resumption may change (`RESUMABLE_FIELDS`).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import jaxvo
from jaxvo.atomic import write_atomic
from jaxvo.config import Config, from_dict, to_dict

CONFIG_FILE = "config.json"
# Fields that may change between a run and its resumption.
RESUMABLE_FIELDS = ("name", "train.steps", "train.checkpoint_every", "train.val_every", "train.val_seq",
                    "train.val_frames")
# The directory name of a rendered dataset (jaxvo.data.synth.cache.dataset_key): it names the
# frames (preset, seed, size, frames, renderer version) wherever the cache lives.
_SYNTH_KEY = re.compile(r"[A-Za-z0-9_]+-seed\d+-\d+x\d+-n\d+-r\d+")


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


def data_root_key(root):
    """A record's `data.root` as compared: a rendered dataset as `synth:<key>` whether the run
    rendered it itself (`synth:<key>`) or was handed its cache directory (`--data .../<key>`, as
    experiments/zoo.py does); any other root as it is."""
    if not isinstance(root, str):
        return root
    name = root.removeprefix("synth:") if root.startswith("synth:") else Path(root).name
    return f"synth:{name}" if _SYNTH_KEY.fullmatch(name) else root


def _data(rec: dict) -> dict:
    data = dict(rec.get("data", {}))
    if "root" in data:
        data["root"] = data_root_key(data["root"])
    return data


def differences(saved: dict, requested: dict, ignore=RESUMABLE_FIELDS) -> list[str]:
    """`field: saved -> requested` lines for every differing field of two records' configs+data."""
    a = _flat({"config": _with_defaults(saved.get("config", {})), "data": _data(saved)})
    b = _flat({"config": requested.get("config", {}), "data": _data(requested)})
    skip = {f"config.{f}" for f in ignore}
    # The data a run trains on is compared through the record's `data` (root, which names the
    # rendered frames, and sequences); the data config only says what to render by default.
    keys = sorted(k for k in (set(a) | set(b)) - skip if not k.startswith("config.data."))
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
