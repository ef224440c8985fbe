"""The KITTI odometry devkit's segment metric (`evaluate_odometry.cpp`), exactly (NumPy).

`kitti_errors`: t_err (%) and r_err (deg / 100 m) over segments of 100..800 m starting every
10 frames. Poses are camera-to-world `(T, 4, 4)` float64, associated by index. Nothing here
aligns: the metric is relative, and the scale policy of a monocular estimate is applied first
(`jaxvo.eval.trajectory.align`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxvo.eval.stats import check_pair
from jaxvo.poses.se3 import rotation_angle

KITTI_LENGTHS = (100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0)  # m, the devkit's
KITTI_STEP = 10  # frames between segment starts (one second at 10 Hz), the devkit's


class KittiSegments(NamedTuple):
    """One record per evaluated segment, in the devkit's order (start-major, then length).

    Attributes:
      first: `(S,)` int start frame.
      last: `(S,)` int end frame.
      length: `(S,)` nominal segment length in m.
      t_err: `(S,)` translation error divided by the length (m/m).
      r_err: `(S,)` rotation error divided by the length (rad/m).
      speed: `(S,)` length / (0.1 s * frames in the segment), m/s at KITTI's 10 Hz.
    """

    first: np.ndarray
    last: np.ndarray
    length: np.ndarray
    t_err: np.ndarray
    r_err: np.ndarray
    speed: np.ndarray


def trajectory_distances(poses: np.ndarray) -> np.ndarray:
    """Cumulative path length along a trajectory.

    Args:
      poses: `(T, 4, 4)` camera-to-world poses.

    Returns:
      `(T,)` distances in m, starting at 0.
    """
    steps = np.linalg.norm(np.diff(np.asarray(poses)[:, :3, 3], axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def kitti_segments(
    gt: np.ndarray,
    est: np.ndarray,
    lengths: tuple[float, ...] = KITTI_LENGTHS,
    step: int = KITTI_STEP,
) -> KittiSegments:
    """Per-segment errors of the KITTI devkit (`calcSequenceErrors`), vectorised.

    For each start `first = 0, step, 2 step, ...` and length L, `last` is the first frame whose
    ground-truth path distance exceeds `dist[first] + L` (strict); segments without one are
    skipped. The error pose is `inv(inv(E_first) @ E_last) @ (inv(G_first) @ G_last)`.

    Args:
      gt: `(T, 4, 4)` ground-truth poses.
      est: `(T, 4, 4)` estimated poses, index-associated with `gt`.
      lengths: segment lengths in m.
      step: frames between segment starts.

    Returns:
      `KittiSegments` (possibly empty when the sequence is shorter than every length).
    """
    gt, est = check_pair(gt, est)
    dist = trajectory_distances(gt)
    lengths_arr = np.asarray(lengths, dtype=np.float64)
    firsts = np.arange(0, len(gt), step)
    first = np.repeat(firsts, len(lengths_arr))
    length = np.tile(lengths_arr, len(firsts))
    # dist is non-decreasing, so side="right" gives the first index with dist > target.
    last = np.searchsorted(dist, dist[first] + length, side="right")
    keep = last < len(gt)
    first, last, length = first[keep], last[keep], length[keep]
    # The devkit inverts with a general matrix inverse; it equals the rigid one up to rounding.
    delta_gt = np.linalg.inv(gt[first]) @ gt[last]
    delta_est = np.linalg.inv(est[first]) @ est[last]
    error = np.linalg.inv(delta_est) @ delta_gt
    t_err = np.linalg.norm(error[:, :3, 3], axis=1) / length
    r_err = rotation_angle(error) / length
    speed = length / (0.1 * (last - first + 1))
    return KittiSegments(first, last, length, t_err, r_err, speed)


def concat_segments(parts: list[KittiSegments]) -> KittiSegments:
    """Pools the segments of several sequences (the devkit's score over a set of sequences)."""
    if not parts:
        raise ValueError("no sequences to pool")
    return KittiSegments(*(np.concatenate(f) for f in zip(*parts)))


def kitti_scores(segments: KittiSegments, lengths: tuple[float, ...] = KITTI_LENGTHS) -> dict:
    """Devkit scores from segment records: means overall and per length.

    Args:
      segments: records from `kitti_segments` (or pooled with `concat_segments`).
      lengths: the lengths to report per length.

    Returns:
      dict with `t_err` (%), `r_err` (deg / 100 m), `n_segments` and `per_length`, a list of
      `{"length": m, "t_err": %, "r_err": deg/100m, "n_segments": int}`; means over no
      segment are NaN.
    """
    def means(mask):
        if not np.any(mask):
            return float("nan"), float("nan")
        return (100.0 * float(np.mean(segments.t_err[mask])),
                float(np.mean(segments.r_err[mask])) * 180.0 / np.pi * 100.0)

    all_mask = np.ones(len(segments.t_err), dtype=bool)
    t, r = means(all_mask)
    per_length = []
    for L in lengths:
        mask = segments.length == float(L)
        lt, lr = means(mask)
        per_length.append({"length": float(L), "t_err": lt, "r_err": lr,
                           "n_segments": int(mask.sum())})
    return {"t_err": t, "r_err": r, "n_segments": int(len(segments.t_err)),
            "per_length": per_length}


def kitti_errors(
    gt: np.ndarray, est: np.ndarray, lengths: tuple[float, ...] | None = None
) -> dict:
    """KITTI devkit segment metric of one sequence (Tables 1, 3 and 5 of the paper).

    Args:
      gt: `(T, 4, 4)` ground-truth poses.
      est: `(T, 4, 4)` estimated poses (already scale-aligned if monocular).
      lengths: segment lengths in m; None for the devkit's 100..800 m.

    Returns:
      `kitti_scores` dict: `t_err` (%), `r_err` (deg / 100 m), `n_segments`, `per_length`.
      With no segment (sequence shorter than the shortest length), `t_err` and `r_err` are NaN.
    """
    lengths = KITTI_LENGTHS if lengths is None else tuple(float(L) for L in lengths)
    return kitti_scores(kitti_segments(gt, est, lengths), lengths)
