"""A render-once cache of synthetic datasets, shared by `pretrain`, `adapt` and the demo.

Datasets live under `$JAXVO_CACHE` (default `~/.cache/jaxvo/synth`) in a directory keyed by
preset, seed, size, frames and renderer version, e.g. `town_sunny-seed0-128x416-n500-r1/`.
Each sequence inside is committed by an atomic rename (see generate.py), so a sequence that is
there is complete; missing sequences are rendered on demand.
"""

from __future__ import annotations

import os
from pathlib import Path

from jaxvo.data.resolve import open_sequence
from jaxvo.data.sequence import Sequence
from jaxvo.data.synth import generate, presets, render


def cache_root(root: str | os.PathLike | None = None) -> Path:
    """`root`, else `$JAXVO_CACHE`, else `~/.cache/jaxvo/synth`."""
    if root is not None:
        return Path(root)
    env = os.environ.get("JAXVO_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "jaxvo" / "synth"


def dataset_key(preset: str, *, seed: int, size: tuple[int, int], frames: int) -> str:
    """Directory name of a cached dataset."""
    return f"{preset}-seed{seed}-{size[0]}x{size[1]}-n{frames}-r{render.VERSION}"


def ensure_dataset(
    preset: str, *, seqs=None, frames: int | None = None, size: tuple[int, int] | None = None, seed: int = 0,
    root: str | os.PathLike | None = None, workers: int | None = None, progress: bool = False,
) -> Path:
    """Renders the sequences of a preset once and returns the dataset root.

    Args:
        preset: preset name.
        seqs: sequence ids (default: the preset's).
        frames: frames per sequence (default: the preset's).
        size: (H, W) px (default: the preset's).
        seed: base seed.
        root: cache root (default `cache_root()`).
        workers: render processes (default: all cores).
        progress: show progress bars.

    Returns:
        the dataset root: open KITTI sequences with `open_sequence(id, data_root=root)`, TUM ones
        at `root / 'rgbd_dataset_synth_XX'` (or use `open_synth`).
    """
    p = presets.get(preset)
    frames = int(frames or p.frames)
    size = tuple(int(s) for s in (size or p.size))
    seqs = [f"{render.seq_number(s):02d}" for s in (seqs or p.seqs)]
    d = cache_root(root) / dataset_key(p.name, seed=seed, size=size, frames=frames)
    for s in seqs:
        if not (generate.sequence_dir(d, p, s) / "synth.json").is_file():
            generate.write_sequence(p, d, s, frames=frames, size=size, seed=seed, workers=workers, progress=progress, overwrite=True,
                                    keep_complete=True)
    return d


def open_synth(preset: str, seq: str = "00", **kwargs) -> Sequence:
    """`ensure_dataset(preset, seqs=[seq], **kwargs)` then open that sequence."""
    root = ensure_dataset(preset, seqs=[seq], **kwargs)
    return open_sequence(generate.sequence_dir(root, preset, seq))
