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

from jaxvo.poses.se3 import matrix_to_quat, quat_to_matrix

KITTI = "kitti"
TUM = "tum"
FORMATS = (KITTI, TUM)
_N_COLUMNS = {KITTI: 12, TUM: 8}
_LAYOUT = {12: "the top 3x4 of a pose, row-major", 8: "timestamp tx ty tz qx qy qz qw"}


class Trajectory(NamedTuple):
    """A trajectory as read from a file.

    Attributes:
      poses: `(T, 4, 4)` float64 camera-to-world poses `T_world_cam`.
      stamps: `(T,)` float64 seconds, increasing; None for KITTI files (index association).
    """

    poses: np.ndarray
    stamps: np.ndarray | None = None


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
        raise ValueError(f"{path}:{number}: expected {n} numbers, got {len(fields)} ({_LAYOUT[n]})")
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
    poses[:, :3, :3] = quat_to_matrix(data[:, 4:8])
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


TUM_HEADER = "# timestamp tx ty tz qx qy qz qw\n"


def _num(x: float, fmt: str | None = None) -> str:
    """`format(x, fmt)`; None: the shortest text that reads back as the same float64."""
    return repr(float(x)) if fmt is None else format(float(x), fmt)


def kitti_line(pose: np.ndarray, fmt: str | None = None) -> str:
    """One KITTI line (no newline) for a `(4, 4)` pose; `fmt` as in `write_kitti`."""
    return " ".join(_num(v, fmt) for v in np.asarray(pose, dtype=np.float64)[:3, :4].reshape(-1))


def tum_line(stamp: float, pose: np.ndarray, fmt: str | None = None) -> str:
    """One TUM line (no newline) for a stamp in seconds and a `(4, 4)` pose; `fmt` as in `write_tum`."""
    pose = np.asarray(pose, dtype=np.float64)
    q = matrix_to_quat(pose[:3, :3])
    return " ".join(_num(v, fmt) for v in (stamp, *pose[:3, 3], *q))


def write_kitti(path: str | os.PathLike, poses: np.ndarray, *, fmt: str | None = None) -> None:
    """Writes `(T, 4, 4)` poses as a KITTI pose file.

    Args:
      path: output file.
      poses: `(T, 4, 4)` camera-to-world poses.
      fmt: a format spec for every number (`"e"`: `%e` as KITTI's own `poses/XX.txt`); None
        writes the shortest text that reads back exactly (estimates).
    """
    with open(path, "w", encoding="utf-8") as f:
        f.writelines(kitti_line(p, fmt) + "\n" for p in np.asarray(poses))


def write_tum(path: str | os.PathLike, stamps: np.ndarray, poses: np.ndarray, *, fmt: str | None = None,
              header: str = TUM_HEADER) -> None:
    """Writes `(T,)` stamps (s) and `(T, 4, 4)` poses as a TUM trajectory file.

    Args:
      path: output file.
      stamps: `(T,)` seconds.
      poses: `(T, 4, 4)` camera-to-world poses.
      fmt: a format spec for every number (`".4f"` as TUM's own `groundtruth.txt`); None writes
        the shortest text that reads back exactly.
      header: comment lines written first.
    """
    stamps, poses = np.asarray(stamps), np.asarray(poses)
    if len(stamps) != len(poses):
        raise ValueError(f"{len(stamps)} stamps for {len(poses)} poses")
    with open(path, "w", encoding="utf-8") as f:
        f.write(header)
        f.writelines(tum_line(t, p, fmt) + "\n" for t, p in zip(stamps, poses))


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
            self._tum.write(TUM_HEADER)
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
