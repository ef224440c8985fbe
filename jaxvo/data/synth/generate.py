"""Rendering a sequence to disk in the KITTI or TUM layout, on all cores, atomically.

A sequence is rendered into a temporary directory next to its destination and renamed into
place only when complete, so a crash or Ctrl-C never leaves a half-written sequence that
looks finished. Frames are rendered by a process pool; each worker holds the `Plan` and writes
its frames' PNGs itself (no images travel between processes).
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from jaxvo.data import image_io, kitti, tum
from jaxvo.data.synth import presets, render
from jaxvo.poses import files

_PLAN: render.Plan | None = None


def sequence_dir(root: str | os.PathLike, preset: presets.Preset | str, seq: str) -> Path:
    """Where `seq` of `preset` lives under a dataset root (KITTI `sequences/XX`, TUM `rgbd_dataset_synth_XX`)."""
    preset = presets.get(preset) if isinstance(preset, str) else preset
    seq = f"{render.seq_number(seq):02d}"
    return Path(root) / ("sequences" if preset.layout == "kitti" else "") / (seq if preset.layout == "kitti" else f"rgbd_dataset_synth_{seq}")


def _init(plan: render.Plan) -> None:
    global _PLAN
    _PLAN = plan


def _render_jobs(jobs: list[tuple]) -> list[float]:
    """Renders and writes `(i, rgb_path, depth_path, depth_scale)` jobs; returns ms per frame."""
    out = []
    for i, rgb_path, depth_path, scale in jobs:
        t = time.perf_counter()
        rgb, depth = render.render_frame(_PLAN, i)
        image_io.write_image(rgb_path, rgb)
        image_io.write_depth(depth_path, depth, scale)
        out.append(1000 * (time.perf_counter() - t))
    return out


def _layout(plan: render.Plan, tmp: Path) -> tuple[Path, list[tuple], dict]:
    """Writes the metadata files of the layout under `tmp`; returns the sequence dir and frame jobs."""
    seq = plan.seq
    if plan.preset.layout == "kitti":
        d = tmp / "sequences" / seq
        (d / "image_2").mkdir(parents=True)
        (d / "depth_2").mkdir()
        (tmp / "poses").mkdir()
        kitti.write_calib(d / "calib.txt", plan.K, render.KITTI_T2)
        kitti.write_times(d / "times.txt", plan.stamps)
        files.write_kitti(tmp / "poses" / f"{seq}.txt", plan.gt_poses, fmt="e")  # %e, as KITTI's own
        jobs = [(i, d / "image_2" / f"{i:06d}.png", d / "depth_2" / f"{i:06d}.png", kitti.DEPTH_SCALE) for i in range(plan.num_frames)]
        return d, jobs, {"poses": f"poses/{seq}.txt"}
    d = tmp / f"rgbd_dataset_synth_{seq}"
    (d / "rgb").mkdir(parents=True)
    (d / "depth").mkdir()
    bag = f"rgbd_dataset_synth_{seq}.bag"
    rgb = [f"rgb/{t:.6f}.png" for t in plan.stamps]
    dep = [f"depth/{t:.6f}.png" for t in plan.depth_stamps]
    tum.write_list(d / "rgb.txt", "color images", plan.stamps, rgb, bag)
    tum.write_list(d / "depth.txt", "depth maps", plan.depth_stamps, dep, bag)
    header = f"# ground truth trajectory\n# file: '{bag}'\n{files.TUM_HEADER}"  # as TUM's own, %.4f
    files.write_tum(d / "groundtruth.txt", plan.gt_stamps, plan.gt_poses, fmt=".4f", header=header)
    K = plan.K
    (d / "camera.txt").write_text(f"# fx fy cx cy (px) at {plan.size[1]}x{plan.size[0]}, pixel centres at integers\n{K[0, 0]:.6f} {K[1, 1]:.6f} {K[0, 2]:.6f} {K[1, 2]:.6f}\n")
    jobs = [(i, d / rgb[i], d / dep[i], tum.DEPTH_SCALE) for i in range(plan.num_frames)]
    return d, jobs, {}


def _pool_context():
    # fork is fastest, but unsafe once JAX (multithreaded) is imported in this process.
    if sys.platform.startswith("linux") and "jax" not in sys.modules:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("forkserver" if sys.platform != "win32" else "spawn")


def _render_all(plan: render.Plan, jobs: list[tuple], workers: int, progress: bool, desc: str) -> list[float]:
    bar = tqdm(total=len(jobs), desc=desc, unit="frame", disable=not progress, leave=False)
    times: list[float] = []
    try:
        if workers <= 1 or len(jobs) < 8:
            _init(plan)
            for job in jobs:
                times += _render_jobs([job])
                bar.update(1)
        else:
            chunk = max(1, min(16, len(jobs) // (4 * workers)))
            chunks = [jobs[i : i + chunk] for i in range(0, len(jobs), chunk)]
            with _pool_context().Pool(workers, initializer=_init, initargs=(plan,)) as pool:
                for t in pool.imap_unordered(_render_jobs, chunks):
                    times += t
                    bar.update(len(t))
    finally:
        bar.close()
    return times


def write_sequence(
    preset: presets.Preset | str, out: str | os.PathLike, seq: str = "00", *, frames: int | None = None, size: tuple[int, int] | None = None,
    seed: int = 0, workers: int | None = None, progress: bool = False, overwrite: bool = False,
    keep_complete: bool = False,
) -> Path:
    """Renders one sequence of `preset` into the dataset root `out`.

    Args:
        preset: a Preset or its name.
        out: dataset root (KITTI: gets `sequences/XX/` and `poses/XX.txt`; TUM: `rgbd_dataset_synth_XX/`).
        seq: sequence id.
        frames: frames to render (default: the preset's).
        size: (H, W) px (default: the preset's).
        seed: base seed.
        workers: render processes (default: all cores; <= 1 renders in this process).
        progress: show a tqdm bar.
        overwrite: replace an existing sequence (otherwise that is a ValueError).
        keep_complete: with `overwrite`, replace only an incomplete sequence: one that another
            process completed while this one rendered is kept as it is (the render cache:
            two processes filling it at once must not delete what the other is reading).

    Returns:
        the sequence directory.
    """
    preset = presets.get(preset) if isinstance(preset, str) else preset
    out = Path(out)
    final = sequence_dir(out, preset, seq)
    if final.exists() and not overwrite:
        raise ValueError(f"{final}: already exists; choose another --out or pass --force to overwrite")
    plan = render.make_plan(preset, seq, frames=frames, size=size, seed=seed)
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{preset.name}-{plan.seq}-", dir=out))
    try:
        d, jobs, extra = _layout(plan, tmp)
        t0 = time.perf_counter()
        times = _render_all(plan, jobs, workers or os.cpu_count() or 1, progress, f"{preset.name} {plan.seq}")
        wall = time.perf_counter() - t0
        manifest = {
            "preset": preset.name, "seq": plan.seq, "seed": seed, "frames": plan.num_frames, "size": list(plan.size),
            "renderer_version": render.VERSION, "layout": preset.layout, "K": plan.K.tolist(),
            "gt_sha256": hashlib.sha256(np.ascontiguousarray(plan.gt_poses).tobytes()).hexdigest(),
            "render_ms_per_frame_median": float(np.median(times)), "wall_s": round(wall, 3), **extra,
        }
        (d / "synth.json").write_text(json.dumps(manifest, indent=1) + "\n")
        if keep_complete and (final / "synth.json").is_file():  # another process finished first
            return final
        if final.exists():  # overwrite
            shutil.rmtree(final)
        final.parent.mkdir(parents=True, exist_ok=True)
        if preset.layout == "kitti":
            (out / "poses").mkdir(exist_ok=True)
            os.replace(tmp / "poses" / f"{plan.seq}.txt", out / "poses" / f"{plan.seq}.txt")
        try:
            os.rename(d, final)  # the commit point
        except OSError:
            if not (final / "synth.json").is_file():  # somebody else finished first: keep theirs
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final
