"""Trajectory files: KITTI 12-column and TUM `stamp tx ty tz qx qy qz qw`.

Poses are camera-to-world `T_world_cam`, NumPy `(T, 4, 4)` float64, as KITTI's `poses/XX.txt`.

- KITTI: one pose a line, the 12 numbers of its top 3x4 block, row-major. No stamps: frames are
  associated by index.
- TUM RGB-D: `timestamp tx ty tz qx qy qz qw` (quaternion scalar last); `#` starts a comment.
  Reading follows TUM's `evaluate_rpe.py`: commas and tabs count as spaces, lines with an
  all-zero quaternion or a NaN are skipped (with a warning), quaternions are normalised.

Both readers raise `ValueError` naming the file and the 1-based line number of a bad line, so
the CLI can print it as is. Files written here are read unchanged by `evo` and the KITTI devkit.
"""

from __future__ import annotations

import os
import warnings
from typing import NamedTuple

import numpy as np

KITTI = "kitti"
TUM = "tum"
FORMATS = (KITTI, TUM)
_N_COLUMNS = {KITTI: 12, TUM: 8}


class Trajectory(NamedTuple):
    """A trajectory as read from a file.

    Attributes:
      poses: `(T, 4, 4)` float64 camera-to-world poses `T_world_cam`.
      stamps: `(T,)` float64 seconds, increasing; None for KITTI files (index association).
    """

    poses: np.ndarray
    stamps: np.ndarray | None = None


# --------------------------------------------------------------------------------------------
# Quaternions (x, y, z, w), scalar last as in TUM files.


def quat_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrices from unit quaternions (normalised here).

    Args:
      q: `(..., 4)` quaternions `(qx, qy, qz, qw)`, not necessarily unit.

    Returns:
      `(..., 3, 3)` rotation matrices.
    """
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    r = np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    )
    return r.reshape(q.shape[:-1] + (3, 3))


def rotation_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternions `(qx, qy, qz, qw)` with `qw >= 0` from rotation matrices.

    Uses the largest-pivot (Shepperd) branch per matrix so it is accurate for all angles.

    Args:
      r: `(..., 3, 3)` rotation matrices.

    Returns:
      `(..., 4)` unit quaternions, scalar last.
    """
    r = np.asarray(r, dtype=np.float64)
    flat = r.reshape(-1, 3, 3)
    m00, m11, m22 = flat[:, 0, 0], flat[:, 1, 1], flat[:, 2, 2]
    # Candidates 4*q_k^2 for k = w, x, y, z; pick the largest to divide by.
    diag = np.stack(
        [1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22],
        axis=-1,
    )
    k = np.argmax(diag, axis=-1)
    s = 2.0 * np.sqrt(np.maximum(diag[np.arange(len(k)), k], 1e-300))
    d21 = flat[:, 2, 1] - flat[:, 1, 2]
    d02 = flat[:, 0, 2] - flat[:, 2, 0]
    d10 = flat[:, 1, 0] - flat[:, 0, 1]
    s01 = flat[:, 0, 1] + flat[:, 1, 0]
    s02 = flat[:, 0, 2] + flat[:, 2, 0]
    s12 = flat[:, 1, 2] + flat[:, 2, 1]
    q = np.empty((len(k), 4))
    cases = [
        (0, np.stack([d21 / s, d02 / s, d10 / s, s / 4], -1)),
        (1, np.stack([s / 4, s01 / s, s02 / s, d21 / s], -1)),
        (2, np.stack([s01 / s, s / 4, s12 / s, d02 / s], -1)),
        (3, np.stack([s02 / s, s12 / s, s / 4, d10 / s], -1)),
    ]
    for idx, val in cases:
        q[k == idx] = val[k == idx]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q[q[:, 3] < 0] *= -1
    return q.reshape(r.shape[:-2] + (4,))


# --------------------------------------------------------------------------------------------
# Reading.


def _data_lines(path: str | os.PathLike):
    """Yields `(line_number, fields)` for non-blank, non-comment lines (1-based numbers)."""
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, start=1):
            text = line.replace(",", " ").replace("\t", " ").strip()
            if not text or text.startswith("#"):
                continue
            yield number, text.split()


def _parse(path, number: int, fields: list[str], n: int) -> list[float]:
    """Parses one line of `n` numbers or raises ValueError naming the file and line."""
    if len(fields) != n:
        raise ValueError(f"{path}:{number}: expected {n} numbers, got {len(fields)}")
    try:
        return [float(v) for v in fields]
    except ValueError:
        bad = next(v for v in fields if not _is_float(v))
        raise ValueError(f"{path}:{number}: cannot parse {bad!r} as a number") from None


def _is_float(text: str) -> bool:
    """Whether `float(text)` succeeds."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def detect_format(path: str | os.PathLike) -> str:
    """Detects a trajectory file's format from its first data line.

    Args:
      path: file to inspect.

    Returns:
      `"kitti"` (12 columns) or `"tum"` (8 columns).

    Raises:
      ValueError: the file has no data line, or its first one has another column count.
    """
    for number, fields in _data_lines(path):
        for fmt, n in _N_COLUMNS.items():
            if len(fields) == n:
                return fmt
        raise ValueError(
            f"{path}:{number}: cannot detect the trajectory format: {len(fields)} columns "
            "(KITTI has 12, TUM has 8)"
        )
    raise ValueError(f"{path}: no poses in file")


def read_kitti(path: str | os.PathLike) -> np.ndarray:
    """Reads a KITTI odometry pose file.

    Args:
      path: file with 12 numbers a line (row-major top 3x4 of `T_world_cam`).

    Returns:
      `(T, 4, 4)` float64 poses.

    Raises:
      ValueError: a line without 12 numbers, a non-numeric or non-finite value (the message
        names the file and line), or an empty file.
    """
    rows = []
    for number, fields in _data_lines(path):
        values = _parse(path, number, fields, 12)
        if not np.all(np.isfinite(values)):
            raise ValueError(f"{path}:{number}: non-finite value in pose")
        rows.append(values)
    if not rows:
        raise ValueError(f"{path}: no poses in file")
    poses = np.zeros((len(rows), 4, 4))
    poses[:, :3, :] = np.asarray(rows).reshape(-1, 3, 4)
    poses[:, 3, 3] = 1.0
    return poses


def read_tum(path: str | os.PathLike) -> Trajectory:
    """Reads a TUM RGB-D trajectory file.

    Lines with an all-zero quaternion or a NaN are skipped with a warning, as TUM's tools do.

    Args:
      path: file with `timestamp tx ty tz qx qy qz qw` lines; `#` lines are comments.

    Returns:
      `Trajectory(poses (T, 4, 4), stamps (T,))`, sorted by stamp.

    Raises:
      ValueError: a line without 8 numbers or a non-numeric value (the message names the file
        and line), or no valid pose. A repeated stamp keeps its last line, with a warning.
    """
    rows, lines, skipped = [], [], []
    for number, fields in _data_lines(path):
        values = _parse(path, number, fields, 8)
        if any(np.isnan(values)) or not any(values[4:8]):
            skipped.append(number)
            continue
        rows.append(values)
        lines.append(number)
    if skipped:
        warnings.warn(
            f"{path}: skipped {len(skipped)} line(s) with NaN or all-zero quaternion "
            f"(first: line {skipped[0]})",
            stacklevel=2,
        )
    if not rows:
        raise ValueError(f"{path}: no poses in file")
    data, lines = np.asarray(rows), np.asarray(lines)
    order = np.argsort(data[:, 0], kind="stable")
    data, lines = data[order], lines[order]
    # A repeated stamp keeps its last line, as the dict of TUM's tools does.
    repeated = np.flatnonzero(np.diff(data[:, 0]) == 0)
    if repeated.size:
        warnings.warn(
            f"{path}: {repeated.size} repeated stamp(s), keeping the last line of each "
            f"(first: line {lines[repeated[0] + 1]} repeats line {lines[repeated[0]]})",
            stacklevel=2,
        )
        keep = np.ones(len(data), dtype=bool)
        keep[repeated] = False
        data = data[keep]
    poses = np.tile(np.eye(4), (len(data), 1, 1))
    poses[:, :3, :3] = quat_to_rotation(data[:, 4:8])
    poses[:, :3, 3] = data[:, 1:4]
    return Trajectory(poses=poses, stamps=data[:, 0])


def read_trajectory(path: str | os.PathLike, fmt: str | None = None) -> Trajectory:
    """Reads a KITTI or TUM trajectory file, detecting the format when not given.

    Args:
      path: trajectory file.
      fmt: `"kitti"`, `"tum"` or None to detect it (`detect_format`).

    Returns:
      `Trajectory`; `stamps` is None for KITTI files.
    """
    fmt = detect_format(path) if fmt is None else fmt
    if fmt == KITTI:
        return Trajectory(poses=read_kitti(path), stamps=None)
    if fmt == TUM:
        return read_tum(path)
    raise ValueError(f"unknown trajectory format {fmt!r} (expected one of {FORMATS})")


# --------------------------------------------------------------------------------------------
# Writing.


def _num(x: float) -> str:
    """Shortest text that reads back as the same float64."""
    return repr(float(x))


def kitti_line(pose: np.ndarray) -> str:
    """One KITTI line (no newline) for a `(4, 4)` pose."""
    return " ".join(_num(v) for v in np.asarray(pose, dtype=np.float64)[:3, :4].reshape(-1))


def tum_line(stamp: float, pose: np.ndarray) -> str:
    """One TUM line (no newline) for a stamp in seconds and a `(4, 4)` pose."""
    pose = np.asarray(pose, dtype=np.float64)
    q = rotation_to_quat(pose[:3, :3])
    return " ".join(_num(v) for v in (stamp, *pose[:3, 3], *q))


def write_kitti(path: str | os.PathLike, poses: np.ndarray) -> None:
    """Writes `(T, 4, 4)` poses as a KITTI pose file."""
    with open(path, "w", encoding="utf-8") as f:
        f.writelines(kitti_line(p) + "\n" for p in np.asarray(poses))


def write_tum(path: str | os.PathLike, stamps: np.ndarray, poses: np.ndarray) -> None:
    """Writes `(T,)` stamps (s) and `(T, 4, 4)` poses as a TUM trajectory file."""
    stamps, poses = np.asarray(stamps), np.asarray(poses)
    if len(stamps) != len(poses):
        raise ValueError(f"{len(stamps)} stamps for {len(poses)} poses")
    with open(path, "w", encoding="utf-8") as f:
        f.write("# timestamp tx ty tz qx qy qz qw\n")
        f.writelines(tum_line(t, p) + "\n" for t, p in zip(stamps, poses))


class TrajectoryWriter:
    """Appends poses to a KITTI and a TUM file at once, flushing after every pose.

    An interrupted run keeps every pose written so far, and `append=True` continues the files
    of an earlier run (frame numbering resumes after their last pose). Use as a context manager:

        with TrajectoryWriter("out/traj_kitti.txt", "out/traj_tum.txt") as w:
            for stamp, T_w_c in stream:
                w.write(T_w_c, stamp)

    Poses are `T_world_cam` in the camera frame of the images used (for KITTI, `poses/XX.txt`
    are cam0 poses; a trajectory from cam2 images differs from them by the small, fixed
    cam0-cam2 offset, which the devkit metric, being relative, barely sees).
    """

    def __init__(self, kitti_path: str | os.PathLike, tum_path: str | os.PathLike, *,
                 append: bool = False):
        """Opens (or, with `append`, continues) both files.

        Args:
          kitti_path: KITTI 12-column output file.
          tum_path: TUM output file.
          append: continue existing files instead of truncating them.
        """
        self.kitti_path, self.tum_path = os.fspath(kitti_path), os.fspath(tum_path)
        self.count = 0
        if append and os.path.exists(self.kitti_path):
            self.count = sum(1 for _ in _data_lines(self.kitti_path))
        mode = "a" if append else "w"
        self._kitti = open(self.kitti_path, mode, encoding="utf-8")
        self._tum = open(self.tum_path, mode, encoding="utf-8")
        if self._tum.tell() == 0:
            self._tum.write("# timestamp tx ty tz qx qy qz qw\n")
            self._tum.flush()

    def write(self, pose: np.ndarray, stamp: float | None = None) -> None:
        """Appends one pose to both files and flushes them.

        Args:
          pose: `(4, 4)` camera-to-world pose.
          stamp: time in seconds for the TUM file; None uses the frame index.
        """
        pose = np.asarray(pose, dtype=np.float64)
        if pose.shape != (4, 4):
            raise ValueError(f"pose must have shape (4, 4), got {pose.shape}")
        stamp = float(self.count) if stamp is None else float(stamp)
        self._kitti.write(kitti_line(pose) + "\n")
        self._tum.write(tum_line(stamp, pose) + "\n")
        for f in (self._kitti, self._tum):
            f.flush()
        self.count += 1

    def close(self) -> None:
        """Closes both files."""
        self._kitti.close()
        self._tum.close()

    def __enter__(self) -> "TrajectoryWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
