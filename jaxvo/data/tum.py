"""TUM RGB-D layout: reading and writing.

```
<seq>/rgb.txt           "# ..." header, then "stamp rgb/stamp.png" per line
<seq>/rgb/*.png         8-bit colour
<seq>/depth.txt         optional, "stamp depth/stamp.png"
<seq>/depth/*.png       16-bit, depth_m * 5000, 0 = missing
<seq>/groundtruth.txt   optional, "timestamp tx ty tz qx qy qz qw" (T_world_cam, ~100 Hz)
<seq>/camera.txt        jaxvo extra: "fx fy cx cy" (real TUM has none: K by freiburg number)
```
Depth frames are matched to colour frames with `associate` (one-to-one within `max_dt`).
Ground truth: a colour frame is *associated* when a groundtruth sample lies within `max_dt`
(0.02 s) of its stamp, as TUM's tools require; its pose is then interpolated at the exact stamp
between the bracketing samples (linear / slerp) when both are within `max_dt`, else taken from
the nearest sample. Unassociated frames are never dropped silently: by default they are an
error; `on_missing_gt='trim'` keeps the longest run of associated frames (recorded in
`meta['trim']`), `'ignore'` opens the sequence without ground truth.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from jaxvo.data import camera
from jaxvo.data.camera import scale_intrinsics
from jaxvo.data.sequence import Sequence, check_sizes
from jaxvo.poses import se3
from jaxvo.poses.associate import associate
from jaxvo.poses.files import read_tum

DEPTH_SCALE = 5000.0


def read_list(path: str | os.PathLike) -> tuple[np.ndarray, list[Path], list[int]]:
    """Parses rgb.txt / depth.txt.

    Returns:
        `(T,)` float64 stamps, the files (resolved against the list's directory) and their line numbers.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "file list not found (expected 'stamp filename' lines)", str(path))
    stamps, files, lines = [], [], []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        parts = s.split()
        try:
            t = float(parts[0])
        except ValueError:
            t = None
        if t is None or len(parts) != 2:
            raise ValueError(f"{path}:{n}: expected 'timestamp filename', got {s[:60]!r}")
        f = path.parent / parts[1]
        if not f.is_file():
            raise FileNotFoundError(2, f"{path}:{n} lists a missing file", str(f))
        stamps.append(t)
        files.append(f)
        lines.append(n)
    if not stamps:
        raise ValueError(f"{path}: no entries; expected 'timestamp filename' lines")
    st = np.array(stamps, np.float64)
    bad = np.nonzero(np.diff(st) <= 0)[0]
    if len(bad):
        raise ValueError(f"{path}:{lines[bad[0] + 1]}: stamp {st[bad[0] + 1]:.6f} is not after the previous one; expected increasing stamps")
    return st, files, lines


def _tum_K(d: Path, size, intrinsics, cam) -> tuple[np.ndarray, str]:
    if intrinsics is not None:
        return camera.parse_intrinsics(intrinsics), "given"
    if cam is None and (d / "camera.txt").is_file():
        return camera.read_intrinsics_file(d / "camera.txt"), "camera.txt"
    cam = cam or camera.freiburg_of(d.name)
    if cam is None:
        raise ValueError(f"{d}: cannot tell the camera; pass intrinsics (fx fy cx cy or a file) or camera=fr1|fr2|fr3|ros (no camera.txt, no 'freiburgN' in the name)")
    if cam not in camera.FREIBURG:
        raise ValueError(f"unknown TUM camera {cam!r}; expected one of {', '.join(camera.FREIBURG)}")
    h0, w0 = camera.FREIBURG_SIZE
    return scale_intrinsics(camera.make_K(*camera.FREIBURG[cam]), size[1] / w0, size[0] / h0), cam


def _gt_at(path: Path, stamps: np.ndarray, lines: list[int], rgb_txt: Path, max_dt: float, on_missing: str):
    traj = read_tum(path)
    gs, gt, gq = traj.stamps, traj.poses[:, :3, 3], se3.matrix_to_quat(traj.poses[:, :3, :3])
    j = np.clip(np.searchsorted(gs, stamps), 1, len(gs) - 1) if len(gs) > 1 else np.zeros(len(stamps), int)
    left, right = gs[j - 1] if len(gs) > 1 else gs[j], gs[j]
    near = np.minimum(np.abs(stamps - left), np.abs(stamps - right))
    ok = near < max_dt
    sel = np.arange(len(stamps))
    if not ok.all():
        i = int(np.nonzero(~ok)[0][0])
        if on_missing == "error":
            raise ValueError(
                f"{path}: no pose within {max_dt} s of rgb frame {i} (stamp {stamps[i]:.6f}, {rgb_txt.name} line {lines[i]}); "
                f"{int((~ok).sum())} of {len(stamps)} frames unassociated (ground truth spans {gs[0]:.4f}-{gs[-1]:.4f}). "
                "Pass on_missing_gt='trim' to keep the longest associated run or 'ignore' to skip ground truth"
            )
        if on_missing == "ignore":
            return None, sel
        if not ok.any():
            raise ValueError(f"{path}: no rgb stamp of {rgb_txt} is within {max_dt} s of a ground-truth pose; expected overlapping time ranges")
        edges = np.diff(np.concatenate([[0], ok.astype(int), [0]]))
        starts, stops = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
        k = int(np.argmax(stops - starts))
        sel = np.arange(starts[k], stops[k])
    st = stamps[sel]
    T = se3.interpolate(gs, gt, gq, st) if len(gs) > 1 else np.repeat(se3.from_rt(se3.quat_to_matrix(gq), gt), len(st), 0)
    if len(gs) > 1:
        jj = j[sel]
        both = (np.abs(st - gs[jj - 1]) < max_dt) & (np.abs(st - gs[jj]) < max_dt)
        nearest = np.where(np.abs(st - gs[jj - 1]) <= np.abs(st - gs[jj]), jj - 1, jj)
        T_near = se3.from_rt(se3.quat_to_matrix(gq[nearest]), gt[nearest])
        T = np.where(both[:, None, None], T, T_near)
    return T, sel


def open_tum(spec: str | os.PathLike, *, intrinsics=None, camera_name: str | None = None, max_dt: float = 0.02, on_missing_gt: str = "error") -> Sequence:
    """Opens a TUM RGB-D sequence.

    Args:
        spec: the sequence directory (holding rgb.txt).
        intrinsics: `(fx, fy, cx, cy)`, 3x3 or a file; else camera.txt, else by freiburg number.
        camera_name: 'fr1', 'fr2', 'fr3' or 'ros' defaults (at 640x480, scaled to the images).
        max_dt: association tolerance (s).
        on_missing_gt: 'error', 'trim' or 'ignore' for frames without ground truth (module doc).

    Returns:
        a Sequence of kind 'tum'.
    """
    if on_missing_gt not in ("error", "trim", "ignore"):
        raise ValueError(f"on_missing_gt must be 'error', 'trim' or 'ignore', got {on_missing_gt!r}")
    d = Path(spec)
    if not d.is_dir():
        raise FileNotFoundError(2, "no such TUM sequence directory", str(d))
    stamps, files, lines = read_list(d / "rgb.txt")
    size = check_sizes(files, str(d / "rgb.txt"))
    K, source = _tum_K(d, size, intrinsics, camera_name)
    sel, gt = np.arange(len(stamps)), None
    if (d / "groundtruth.txt").is_file():
        gt, sel = _gt_at(d / "groundtruth.txt", stamps, lines, d / "rgb.txt", max_dt, on_missing_gt)
    depth_files, depth_stamps = None, None
    if (d / "depth.txt").is_file():
        ds, dfiles, _ = read_list(d / "depth.txt")
        pairs = associate(stamps[sel], ds, max_dt=max_dt)
        depth_files = [None] * len(sel)
        depth_stamps = np.full(len(sel), np.nan)
        for i, j in pairs:
            depth_files[i], depth_stamps[i] = dfiles[j], ds[j]
        depth_files = tuple(depth_files)
    meta = {"intrinsics_from": source, "depth_stamps": depth_stamps, "trim": (int(sel[0]), int(sel[-1]) + 1)}
    return Sequence(d.name, "tum", K, size, stamps[sel], gt, d, tuple(files[i] for i in sel), depth_files, DEPTH_SCALE, meta=meta,
                    gt_format="tum")


def write_list(path: str | os.PathLike, what: str, stamps: np.ndarray, files: list[str], bag: str) -> None:
    """Writes rgb.txt / depth.txt with TUM's three-line header (`what`: 'color images' or 'depth maps')."""
    head = f"# {what}\n# file: '{bag}'\n# timestamp filename\n"
    Path(path).write_text(head + "".join(f"{t:.6f} {f}\n" for t, f in zip(stamps, files)))
