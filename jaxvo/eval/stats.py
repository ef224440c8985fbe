"""Helpers the evaluation protocols share: the index-associated pair check, summary statistics."""

from __future__ import annotations

import numpy as np


def check_pair(gt: np.ndarray, est: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
