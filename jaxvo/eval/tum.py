"""TUM RGB-D's relative pose error and ATE, exactly as its tools compute them (NumPy).

- `rpe`: `evaluate_rpe.py --fixed_delta --delta 1 --delta_unit s` (m/s and deg/s).
- `ate_rmse`: `evaluate_ate.py` (RMSE of position differences, after the one-to-one stamp
  association of `jaxvo.poses.associate` within 0.02 s and the alignment of
  `jaxvo.eval.trajectory.align`).

Poses are camera-to-world `(T, 4, 4)` float64 with stamps in seconds.
"""

from __future__ import annotations

import random
from typing import NamedTuple

import numpy as np

from jaxvo.eval.stats import summary_stats
from jaxvo.poses.se3 import inverse, rotation_angle


def nearest_index(sorted_stamps: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Index of the nearest stamp for each query (ties go to the earlier stamp).

    Args:
      sorted_stamps: `(N,)` increasing stamps.
      queries: `(M,)` stamps to look up.

    Returns:
      `(M,)` int indices into `sorted_stamps`.
    """
    stamps = np.asarray(sorted_stamps, dtype=np.float64)
    q = np.asarray(queries, dtype=np.float64)
    hi = np.clip(np.searchsorted(stamps, q), 1, len(stamps) - 1)
    lo = hi - 1
    if len(stamps) == 1:
        return np.zeros(len(q), dtype=int)
    take_hi = np.abs(stamps[hi] - q) < np.abs(stamps[lo] - q)
    return np.where(take_hi, hi, lo)


class RpePairs(NamedTuple):
    """The pose pairs of `rpe` and their errors, in `rpe`'s order (sampled beyond the cap).

    Attributes:
      first: `(P,)` int estimate index of each pair's first pose (stamp `t_i`).
      second: `(P,)` int estimate index of the pose nearest `t_i + delta`.
      trans: `(P,)` translational error, m per `delta`.
      rot: `(P,)` rotational error, rad per `delta`.
    """

    first: np.ndarray
    second: np.ndarray
    trans: np.ndarray
    rot: np.ndarray


def rpe_pairs(
    gt_stamps: np.ndarray,
    gt: np.ndarray,
    est_stamps: np.ndarray,
    est: np.ndarray,
    *,
    delta: float = 1.0,
    max_pairs: int = 10000,
    seed: int = 0,
) -> RpePairs:
    """Per-pair errors of `rpe` (same pairs, same order), e.g. to plot RPE over time.

    Args: as `rpe`.

    Returns:
      `RpePairs` (possibly empty). Unlike `rpe`, one pair is kept when only one is found.
    """
    gt_stamps = np.asarray(gt_stamps, dtype=np.float64)
    est_stamps = np.asarray(est_stamps, dtype=np.float64)
    if len(gt_stamps) < 2 or len(est_stamps) < 2:
        raise ValueError("RPE needs at least 2 poses in each trajectory")
    i = np.arange(len(est_stamps))
    j = nearest_index(est_stamps, est_stamps + delta)
    keep = j != len(est_stamps) - 1
    i, j = i[keep], j[keep]
    if max_pairs and len(i) > max_pairs:
        chosen = np.asarray(random.Random(seed).sample(range(len(i)), max_pairs))
        i, j = i[chosen], j[chosen]
    max_dt = 2.0 * float(np.median(np.diff(gt_stamps)))
    gi = nearest_index(gt_stamps, est_stamps[i])
    gj = nearest_index(gt_stamps, est_stamps[j])
    ok = ((np.abs(gt_stamps[gi] - est_stamps[i]) <= max_dt)
          & (np.abs(gt_stamps[gj] - est_stamps[j]) <= max_dt))
    i, j, gi, gj = i[ok], j[ok], gi[ok], gj[ok]
    gt, est = np.asarray(gt, dtype=np.float64), np.asarray(est, dtype=np.float64)
    delta_est = inverse(est[j]) @ est[i]
    delta_gt = inverse(gt[gj]) @ gt[gi]
    error = inverse(delta_est) @ delta_gt
    return RpePairs(i, j, np.linalg.norm(error[:, :3, 3], axis=1), rotation_angle(error))


def rpe(
    gt_stamps: np.ndarray,
    gt: np.ndarray,
    est_stamps: np.ndarray,
    est: np.ndarray,
    *,
    delta: float = 1.0,
    max_pairs: int = 10000,
    seed: int = 0,
) -> dict:
    """TUM relative pose error with a fixed time delta (`evaluate_rpe.py --fixed_delta`).

    Pairs are formed on the estimate's stamps: for each i, j is the estimate stamp closest to
    `t_i + delta`, and the pair is dropped when j is the last stamp. Beyond `max_pairs` pairs,
    `max_pairs` are sampled with Python's `random.Random(seed).sample`. Ground truth is matched
    to both stamps by nearest stamp within twice its median interval (else the pair is
    dropped). Error pose `E = inv(inv(P_j) @ P_i) @ (inv(G_j) @ G_i)`. The pairs themselves:
    `rpe_pairs`.

    Args:
      gt_stamps: `(N,)` increasing ground-truth stamps in s.
      gt: `(N, 4, 4)` ground-truth poses.
      est_stamps: `(M,)` increasing estimate stamps in s.
      est: `(M, 4, 4)` estimated poses (scale-aligned if monocular).
      delta: time between the poses of a pair, in s (1 s: the paper's Table 4, m/s).
      max_pairs: cap on the number of pairs (0: no cap).
      seed: seed of the sampling beyond the cap.

    Returns:
      dict with `n_pairs` and `rpe_trans_{rmse,mean,median,std,min,max}` (m per `delta`,
      i.e. m/s for 1 s) and `rpe_rot_*` (deg per `delta`). With fewer than 2 pairs, the
      statistics are NaN (the TUM tool gives up there).
    """
    pairs = rpe_pairs(gt_stamps, gt, est_stamps, est, delta=delta, max_pairs=max_pairs, seed=seed)
    trans, rot = pairs.trans, pairs.rot
    if len(trans) < 2:
        trans, rot = trans[:0], rot[:0]
    out = {"n_pairs": int(len(trans)), "rpe_delta": float(delta)}
    out.update(summary_stats(trans, "rpe_trans"))
    out.update(summary_stats(rot, "rpe_rot", 180.0 / np.pi))
    return out


def ate_rmse(gt_positions: np.ndarray, est_positions: np.ndarray) -> float:
    """Absolute trajectory error: RMSE of position differences, `sqrt(mean ||p - g||^2)`.

    Args:
      gt_positions: `(N, 3)` ground-truth positions.
      est_positions: `(N, 3)` associated, already aligned estimated positions.

    Returns:
      RMSE in m (NaN for no position).
    """
    d = np.asarray(est_positions, dtype=np.float64) - np.asarray(gt_positions, dtype=np.float64)
    if d.size == 0:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum(d * d, axis=-1))))
