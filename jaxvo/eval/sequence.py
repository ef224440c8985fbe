"""The benchmark protocol of a sequence, chosen from its declared ground-truth format.

A sequence whose loader declares stamped ground truth (`seq.gt_format == "tum"`: the TUM
layout) is scored by stamps with TUM's RPE/ATE; every other (KITTI, folders and videos with a
KITTI pose file) by frame index with the KITTI devkit. Both with `scale` alignment: monocular estimates, as in the paper.
"""

from __future__ import annotations

import numpy as np

from jaxvo.eval.report import evaluate
from jaxvo.poses.files import Trajectory

DEVKIT_MIN_PATH = 900.0  # m: the devkit's 100..800 m segments need at least this much path


def segment_lengths(gt: np.ndarray) -> tuple[float, ...] | None:
    """The KITTI segment lengths for a ground-truth path: None (the devkit's 100..800 m) for paths
    of at least `DEVKIT_MIN_PATH`, else a quarter and a half of the path (labelled NON-STANDARD
    by the evaluation)."""
    path = float(np.sum(np.linalg.norm(np.diff(np.asarray(gt)[:, :3, 3], axis=0), axis=1)))
    if path >= DEVKIT_MIN_PATH:
        return None
    return tuple(float(x) for x in np.round([path / 4, path / 2], 2) if x > 0) or None


def headline_keys(gt_format: str) -> tuple[str, ...]:
    """The metrics a run and a table lead with for a ground-truth format: KITTI t_err / r_err,
    TUM RPE (m/s) and ATE (m)."""
    return ("rpe_trans_rmse", "ate_rmse") if gt_format == "tum" else ("t_err", "r_err")


def headline(result: dict) -> dict:
    """What a run's metrics.json carries from `evaluate_sequence`'s result besides the whole of
    it: the headline metrics of its format, the ATE, the alignment and the protocol."""
    keys = dict.fromkeys(headline_keys(result["format"]) + ("ate_rmse", "align", "protocol"))
    return {k: result[k] for k in keys}


def evaluate_sequence(seq, est: np.ndarray) -> dict:
    """`jaxvo.eval.evaluate` of the estimate `(T, 4, 4)` against `seq`'s ground truth, by the
    sequence's declared format (module doc)."""
    gt = np.asarray(seq.gt_poses, np.float64)
    if seq.gt_format == "tum":
        return evaluate(Trajectory(gt, seq.stamps), Trajectory(est, seq.stamps), fmt="tum", align="scale")
    return evaluate(gt, est, fmt="kitti", align="scale", lengths=segment_lengths(gt))
