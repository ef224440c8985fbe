"""Trajectory error metrics, exactly as the benchmarks' own tools compute them (NumPy).

- `kitti_errors`: the KITTI odometry devkit's segment metric (`evaluate_odometry.cpp`):
  t_err (%) and r_err (deg / 100 m) over segments of 100..800 m starting every 10 frames.
- `rpe`: TUM's `evaluate_rpe.py --fixed_delta --delta 1 --delta_unit s` (m/s and deg/s).
- `ate_rmse`: TUM's `evaluate_ate.py` (RMSE of position differences after the one-to-one
  stamp association within 0.02 s of `jaxvo.poses.associate`; the alignment happens before,
  in `trajectory.align`).
- `snippet_ate`: the legacy 5-frame snippet ATE of SfMLearner, for comparison with that
  family's numbers only (it divides the RMSE by sqrt(5) again, as the original code does).

All take camera-to-world poses `(T, 4, 4)` float64 and return plain floats and arrays. None of
them aligns: rigid-invariant metrics (KITTI, RPE) do not need it, and the scale policy of a
monocular estimate is applied first (`jaxvo.eval.trajectory.align`).
"""

from __future__ import annotations

import random
from typing import NamedTuple

import numpy as np

from jaxvo.poses.se3 import inverse, rotation_angle

KITTI_LENGTHS = (100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0)  # m, the devkit's
KITTI_STEP = 10  # frames between segment starts (one second at 10 Hz), the devkit's


def _check_pair(gt: np.ndarray, est: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Checks two index-associated trajectories and returns them as float64."""
    gt, est = np.asarray(gt, dtype=np.float64), np.asarray(est, dtype=np.float64)
    for name, p in (("ground truth", gt), ("estimate", est)):
        if p.ndim != 3 or p.shape[1:] != (4, 4):
            raise ValueError(f"{name} poses must have shape (T, 4, 4), got {p.shape}")
    if len(gt) != len(est):
        raise ValueError(
            f"ground truth has {len(gt)} poses but the estimate has {len(est)}: "
            "KITTI-format trajectories are associated by index and must have equal length"
        )
    if len(gt) < 2:
        raise ValueError(f"a trajectory needs at least 2 poses, got {len(gt)}")
    return gt, est


# --------------------------------------------------------------------------------------------
# KITTI devkit.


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
    gt, est = _check_pair(gt, est)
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


# --------------------------------------------------------------------------------------------
# TUM RGB-D.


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


def summary_stats(x: np.ndarray, prefix: str, factor: float = 1.0) -> dict:
    """RMSE, mean, median, std, min and max of `factor * x`.

    Args:
      x: `(N,)` errors.
      prefix: key prefix, e.g. `"rpe_trans"` gives `rpe_trans_rmse`, ...
      factor: unit conversion applied first.

    Returns:
      dict of six floats (NaN for no data).
    """
    x = factor * np.asarray(x, dtype=np.float64)
    if x.size == 0:
        nan = float("nan")
        return {f"{prefix}_{k}": nan for k in ("rmse", "mean", "median", "std", "min", "max")}
    return {
        f"{prefix}_rmse": float(np.sqrt(np.mean(x * x))),
        f"{prefix}_mean": float(np.mean(x)),
        f"{prefix}_median": float(np.median(x)),
        f"{prefix}_std": float(np.std(x)),
        f"{prefix}_min": float(np.min(x)),
        f"{prefix}_max": float(np.max(x)),
    }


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


# --------------------------------------------------------------------------------------------
# Legacy SfMLearner protocol.


def snippet_ate(gt: np.ndarray, est: np.ndarray, snippet: int = 5) -> dict:
    """LEGACY 5-frame snippet ATE of SfMLearner (Zhou et al. 2017), for comparison only.

    For every run of `snippet` consecutive frames (stride 1), positions relative to the
    snippet's first frame, a per-snippet least-squares scale, and
    `ATE_k = sqrt(sum ||s p_i - g_i||^2) / snippet`: the original code divides by the frame
    count, not its square root, so this is RMSE / sqrt(snippet). The true per-snippet RMSE,
    `sqrt(sum / snippet)`, is reported beside it.

    Args:
      gt: `(T, 4, 4)` ground-truth poses.
      est: `(T, 4, 4)` estimated poses, index-associated (any scale).
      snippet: frames per snippet.

    Returns:
      dict with `ate5_legacy_mean`, `ate5_legacy_std` (m, SfMLearner's numbers),
      `ate5_rmse_mean` (m, the true RMSE) and `n_snippets`; NaN when `T < snippet`.
    """
    gt, est = _check_pair(gt, est)
    n = len(gt) - snippet + 1
    if n < 1:
        nan = float("nan")
        return {"ate5_legacy_mean": nan, "ate5_legacy_std": nan, "ate5_rmse_mean": nan,
                "n_snippets": 0}
    idx = np.arange(n)[:, None] + np.arange(snippet)[None, :]

    def local(p):
        # Positions of frames k..k+snippet-1 in frame k: inv(P_k) @ P_{k+i}.
        return (inverse(p[idx[:, :1]]) @ p[idx])[..., :3, 3]

    g, p = local(gt), local(est)
    denom = np.sum(p * p, axis=(1, 2))
    s = np.where(denom > 0, np.sum(g * p, axis=(1, 2)) / np.where(denom > 0, denom, 1.0), 0.0)
    sq = np.sum((s[:, None, None] * p - g) ** 2, axis=(1, 2))
    legacy = np.sqrt(sq) / snippet
    return {
        "ate5_legacy_mean": float(np.mean(legacy)),
        "ate5_legacy_std": float(np.std(legacy)),
        "ate5_rmse_mean": float(np.mean(np.sqrt(sq / snippet))),
        "n_snippets": int(n),
    }
