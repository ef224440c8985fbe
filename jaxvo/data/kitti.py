"""KITTI odometry layout: reading and writing.

```
<root>/sequences/XX/image_2/000000.png   colour images of cam2
<root>/sequences/XX/calib.txt            "P0: " .. "P3: ", "Tr: " (12 floats each); P2 gives K
<root>/sequences/XX/times.txt            one time (s) per line
<root>/poses/XX.txt                      optional ground truth: 12 floats a line, T_world_cam0
<root>/sequences/XX/depth_2/000000.png   jaxvo extra (synthetic data): uint16 depth_m * 256
```
`P2 = K [I | t2]` projects cam0 coordinates into image_2, so `T_cam2_cam0 = [I | t2]`. The
ground truth (cam0 poses) is re-expressed for cam2 as `T_c2_c0 @ P_i @ T_c0_c2`: pose 0 is
still the identity and relative motions are exactly those of the images.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from jaxvo.data import camera
from jaxvo.data.sequence import Sequence, check_sizes
from jaxvo.poses import se3
from jaxvo.poses.files import read_kitti

DEPTH_SCALE = 256.0


def sequence_dir(spec: str | os.PathLike, data_root: str | os.PathLike | None = None) -> Path:
    """Directory of a KITTI sequence given as a directory or as an id under `data_root`."""
    p = Path(spec)
    if p.is_dir():
        return p
    if data_root is not None:
        for cand in (Path(data_root) / "sequences" / str(spec), Path(data_root) / str(spec)):
            if cand.is_dir():
                return cand
        raise FileNotFoundError(2, f"no KITTI sequence {spec!r} (expected <root>/sequences/{spec}/)", str(Path(data_root) / "sequences" / str(spec)))
    raise FileNotFoundError(2, "no such sequence directory", str(p))


def _floats(path: Path, n: int, line: str, lineno: int) -> np.ndarray:
    try:
        vals = np.array([float(v) for v in line.split()], np.float64)
    except ValueError:
        raise ValueError(f"{path}:{lineno}: cannot parse numbers in {line.strip()[:60]!r}") from None
    if len(vals) != n:
        raise ValueError(f"{path}:{lineno}: found {len(vals)} numbers, expected {n}")
    return vals


def read_calib(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Parses calib.txt into `{key: (3, 4) float64}` (P0..P3, Tr; other 12-float keys too)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "calibration file not found (expected calib.txt with P0-P3 and Tr)", str(path))
    out = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        key, sep, rest = line.partition(":")
        if not sep:
            raise ValueError(f"{path}:{n}: expected 'KEY: 12 numbers', got {line.strip()[:60]!r}")
        out[key.strip()] = _floats(path, 12, rest, n).reshape(3, 4)
    return out


def read_times(path: str | os.PathLike) -> np.ndarray:
    """Parses times.txt: `(T,)` float64 seconds."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "times file not found (expected times.txt, one time per line)", str(path))
    lines = [(n, l) for n, l in enumerate(path.read_text().splitlines(), 1) if l.strip()]
    return np.array([_floats(path, 1, l, n)[0] for n, l in lines], np.float64)


def open_kitti(spec: str | os.PathLike, *, data_root: str | os.PathLike | None = None, intrinsics=None) -> Sequence:
    """Opens a KITTI odometry sequence (image_2 with P2).

    Args:
        spec: the sequence directory, or its id ('00') with `data_root`.
        data_root: the dataset root holding `sequences/` and `poses/`.
        intrinsics: optional override of P2's K: `(fx, fy, cx, cy)`, 3x3 or a file.

    Returns:
        a Sequence of kind 'kitti'.
    """
    d = sequence_dir(spec, data_root)
    img_dir = d / "image_2"
    if not img_dir.is_dir():
        raise FileNotFoundError(2, "missing image directory (expected image_2/ with one PNG per frame)", str(img_dir))
    files = sorted(p for p in img_dir.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
    if not files:
        raise ValueError(f"{img_dir}: no images found; expected 000000.png, 000001.png, ...")
    calib = read_calib(d / "calib.txt")
    if "P2" not in calib:
        raise ValueError(f"{d / 'calib.txt'}: no P2 (found {', '.join(calib) or 'nothing'}); expected 'P2: ' with 12 numbers, the projection of image_2")
    P2 = calib["P2"]
    K = P2[:, :3].copy()
    t2 = np.linalg.solve(K, P2[:, 3])
    if intrinsics is not None:
        K = camera.parse_intrinsics(intrinsics)
    stamps = read_times(d / "times.txt")
    if len(stamps) != len(files):
        raise ValueError(f"{d / 'times.txt'}: {len(stamps)} times but {img_dir} has {len(files)} images; expected one time per image")
    size = check_sizes(files, str(img_dir))
    gt = None
    pose_file = d.parent.parent / "poses" / f"{d.name}.txt"
    if pose_file.is_file():
        P = read_kitti(pose_file)
        if len(P) != len(files):
            fewer = "fewer" if len(files) < len(P) else "more"
            raise ValueError(f"{pose_file}: {len(P)} poses but {img_dir} has {len(files)} images ({fewer} images than poses); expected one pose per image")
        T_c2_c0 = se3.from_rt(np.eye(3), t2)
        gt = T_c2_c0 @ P @ se3.inverse(T_c2_c0)
    depth_files = None
    depth_dir = d / "depth_2"
    if depth_dir.is_dir():
        dfiles = sorted(depth_dir.glob("*.png"))
        if [f.stem for f in dfiles] != [f.stem for f in files]:
            raise ValueError(f"{depth_dir}: {len(dfiles)} depth maps do not match the {len(files)} images of {img_dir} one to one; expected the same file names")
        depth_files = tuple(dfiles)
    meta = {"T_cam0_cam": se3.from_rt(np.eye(3), -t2), "calib": calib, "pose_file": pose_file if gt is not None else None}
    return Sequence(d.name, "kitti", K, size, stamps, gt, d, tuple(files), depth_files, DEPTH_SCALE, meta=meta)


def write_calib(path: str | os.PathLike, K: np.ndarray, t2=(0.06, 0.0, 0.0)) -> None:
    """Writes calib.txt: P0 = K[I|0], P1 = K[I|(-0.537, 0, 0)], P2 = K[I|t2], P3 = K[I|t2 - 0.537 x], Tr."""
    K = np.asarray(K, np.float64)
    t2 = np.asarray(t2, np.float64)
    base = np.array([-0.537, 0.0, 0.0])
    Ps = {"P0": np.zeros(3), "P1": base, "P2": t2, "P3": t2 + base}
    lines = [f"{k}: " + " ".join(f"{v:.12e}" for v in (K @ np.hstack([np.eye(3), t[:, None]])).ravel()) for k, t in Ps.items()]
    Tr = np.array([[0.0, -1, 0, 0], [0, 0, -1, -0.08], [1, 0, 0, -0.27]])  # velodyne -> cam0 (unused)
    lines.append("Tr: " + " ".join(f"{v:.12e}" for v in Tr.ravel()))
    Path(path).write_text("\n".join(lines) + "\n")


def write_times(path: str | os.PathLike, stamps: np.ndarray) -> None:
    """Writes times.txt (%e, one per line)."""
    Path(path).write_text("".join(f"{t:e}\n" for t in stamps))
