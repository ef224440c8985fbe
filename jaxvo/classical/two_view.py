"""Two-view relative pose of a calibrated monocular camera: essential matrix + chirality.

`relative_pose(pts_prev, pts_cur, K)` estimates `T_prev_cur`, the pose of the current camera
in the previous camera's frame (`p_prev = T_prev_cur @ p_cur`, the convention of
`jaxvo.geometry.se3` and of the pose chain `T_world_cur = T_world_prev @ T_prev_cur`), from
matched pixels: `cv2.findEssentialMat` with a robust estimator, then `cv2.recoverPose`
(cheirality check). The estimator is OpenCV's MAGSAC++ (`cv2.USAC_MAGSAC`, a RANSAC with
threshold-free scoring and local optimisation) by default; plain `cv2.RANSAC` and LMedS are the
alternatives. On the synthetic town sequences at 128x416 MAGSAC++ roughly quarters RANSAC's
per-frame rotation error at the same threshold (docs/baseline.md).

OpenCV's `(R, t)` map points from the first camera into the second, `x_cur = R x_prev + t`,
i.e. they are `T_cur_prev`; the result is its inverse `[R^T | -R^T t]`. A monocular pair fixes
translation only up to scale, so `|t| = 1` for every pair: the evaluation's global scale
alignment is the only scale. NumPy/OpenCV only.
"""

from __future__ import annotations

from typing import NamedTuple

import cv2
import numpy as np

# Why a pair gave no pose (the keys of `metrics.json`'s `failures`).
FAIL_TRACKS = "few_tracks"  # fewer matches than `min_points`
FAIL_PARALLAX = "no_parallax"  # median flow below `min_flow_px`: no baseline to triangulate
FAIL_ESSENTIAL = "degenerate_E"  # findEssentialMat found no (single) essential matrix
FAIL_INLIERS = "few_inliers"  # recoverPose kept too few points in front of both cameras
FAILURES = (FAIL_TRACKS, FAIL_PARALLAX, FAIL_ESSENTIAL, FAIL_INLIERS)
ESTIMATORS = {"magsac": cv2.USAC_MAGSAC, "ransac": cv2.RANSAC, "lmeds": cv2.LMEDS}


class TwoView(NamedTuple):
    """The outcome of one pair.

    Attributes:
        T_prev_cur: `(4, 4)` float64 pose of the current camera in the previous one's frame with
            a unit translation, or None when the pair failed.
        inliers: matches that passed RANSAC and the cheirality check (0 on failure before it).
        failure: None, or one of `FAILURES`.
    """

    T_prev_cur: np.ndarray | None
    inliers: int
    failure: str | None


def invert_opencv_pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """`T_prev_cur` `(4, 4)` from OpenCV's `(R (3, 3), t (3,) or (3, 1))` with `x_cur = R x_prev + t`."""
    R = np.asarray(R, np.float64).reshape(3, 3)
    t = np.asarray(t, np.float64).reshape(3)
    T = np.eye(4)
    T[:3, :3] = R.T
    T[:3, 3] = -R.T @ t
    return T


def relative_pose(pts_prev: np.ndarray, pts_cur: np.ndarray, K: np.ndarray, *, estimator: str = "magsac",
                  ransac_px: float = 0.5, prob: float = 0.999, min_points: int = 8, min_inliers: int = 8,
                  min_inlier_ratio: float = 0.5, min_flow_px: float = 0.5, max_depth: float = 1000.0) -> TwoView:
    """Relative pose from matched pixels of two views of one camera.

    Args:
        pts_prev: `(P, 2)` pixel coordinates (x, y) in the previous image.
        pts_cur: `(P, 2)` the same points in the current image.
        K: `(3, 3)` intrinsics (px) of both images.
        estimator: 'magsac' (MAGSAC++), 'ransac' or 'lmeds' (`ESTIMATORS`).
        ransac_px: RANSAC threshold, distance to the epipolar line (px; unused by LMedS).
        prob: RANSAC confidence.
        min_points: fewer matches is a failure (5 is the minimal solver's; more for stability).
        min_inliers: fewer cheirality inliers is a failure.
        min_inlier_ratio: so is a smaller fraction of the RANSAC inliers: with no single
            decomposition in front of both cameras the translation direction is noise.
        max_depth: points triangulated further than this (in units of the unit baseline) do
            not count as cheirality inliers. OpenCV's default of 50 drops most of a driving
            scene (0.5 m steps: everything beyond 25 m) and so says nothing about the pose.
        min_flow_px: a median displacement below this (px) is a failure: with no parallax the
            essential matrix is undetermined (identical frames, a stopped camera).

    Returns:
        a `TwoView`: `T_prev_cur` with `|t| = 1`, or the failure's name.
    """
    p0 = np.ascontiguousarray(np.asarray(pts_prev, np.float64).reshape(-1, 2))
    p1 = np.ascontiguousarray(np.asarray(pts_cur, np.float64).reshape(-1, 2))
    if p0.shape != p1.shape:
        raise ValueError(f"relative_pose: {p0.shape} previous points but {p1.shape} current ones")
    if estimator not in ESTIMATORS:
        raise ValueError(f"relative_pose: estimator {estimator!r}, expected one of {', '.join(ESTIMATORS)}")
    K = np.asarray(K, np.float64)
    if K.shape != (3, 3):
        raise ValueError(f"relative_pose: K must be 3x3, got {K.shape}")
    if len(p0) < max(min_points, 5):
        return TwoView(None, 0, FAIL_TRACKS)
    if np.median(np.linalg.norm(p1 - p0, axis=1)) < min_flow_px:
        return TwoView(None, 0, FAIL_PARALLAX)
    E, mask = cv2.findEssentialMat(p0, p1, K, method=ESTIMATORS[estimator], prob=prob, threshold=ransac_px)
    # Several 3x3 solutions stacked (3k x 3) means RANSAC could not pick one: degenerate.
    if E is None or E.shape != (3, 3) or not np.all(np.isfinite(E)):
        return TwoView(None, 0, FAIL_ESSENTIAL)
    ransac_inliers = int(np.count_nonzero(mask)) if mask is not None else len(p0)
    inliers, R, t, _, _ = cv2.recoverPose(E, p0, p1, K, distanceThresh=max_depth, mask=mask)
    if int(inliers) < max(min_inliers, min_inlier_ratio * ransac_inliers):
        return TwoView(None, int(inliers), FAIL_INLIERS)
    return TwoView(invert_opencv_pose(R, t), int(inliers), None)
