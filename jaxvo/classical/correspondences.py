"""Fixed-size sets of epipolar-inlier correspondences between consecutive frames, for the
epipolar loss (`loss.lambda_e`, jaxvo/losses/epipolar.py).

For each pair `(t - 1, t)` of a window: Shi-Tomasi corners in `I_{t-1}`, pyramidal LK into
`I_t` with a forward-backward check (tracks.py), then the RANSAC inliers of an essential matrix
(`cv2.findEssentialMat`). Up to `count` of them are kept, the rest of the `(count, 4)` slots are
padding with weight 0, so that a batch of windows has one static shape under `jit`. A pair with
too few matches or too little parallax gets all-zero weights and contributes nothing.

Host-side NumPy/OpenCV, deterministic (no random sampling beyond RANSAC's, which OpenCV seeds
identically on every call), so an augmented, matched run still resumes exactly.
"""

from __future__ import annotations

import cv2
import numpy as np

from jaxvo.classical.tracks import TrackConfig, initial_state, to_gray, track


def pair_matches(prev: np.ndarray, cur: np.ndarray, K: np.ndarray, count: int, *, ransac_px: float = 1.0,
                 min_matches: int = 8, min_flow_px: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Epipolar-inlier correspondences of one pair.

    Args:
        prev, cur: `(H, W, 3)` images in [0, 1] (float) or uint8.
        K: `(3, 3)` intrinsics (px) at that size.
        count: slots in the result.
        ransac_px: RANSAC threshold (distance to the epipolar line, px).
        min_matches: fewer inliers than this gives no matches (all weights 0).
        min_flow_px: a median displacement below this gives no matches (no parallax).

    Returns:
        `points` `(count, 4)` float32 rows `(u_prev, v_prev, u_cur, v_cur)` in px, and `weight`
        `(count,)` float32, 1 for a match and 0 for padding.
    """
    points = np.zeros((count, 4), np.float32)
    weight = np.zeros((count,), np.float32)
    h, w = prev.shape[:2]
    cfg = TrackConfig(features=4 * count, lk_window_px=max(7, min(21, (min(h, w) // 4) | 1)),
                      lk_levels=2 if min(h, w) >= 48 else 1)
    state, _, _ = track(initial_state(), to_gray(_uint8(prev)), cfg)
    _, p0, p1 = track(state, to_gray(_uint8(cur)), cfg)
    if len(p0) < min_matches or np.median(np.linalg.norm(p1 - p0, axis=1)) < min_flow_px:
        return points, weight
    E, mask = cv2.findEssentialMat(p0.astype(np.float64), p1.astype(np.float64), np.asarray(K, np.float64),
                                   method=cv2.RANSAC, prob=0.999, threshold=ransac_px)
    if E is None or E.shape != (3, 3) or mask is None:
        return points, weight
    inl = mask.ravel().astype(bool)
    if inl.sum() < min_matches:
        return points, weight
    p0, p1 = p0[inl], p1[inl]
    # Evenly spaced over the detector's order (strongest corners first), at most `count`.
    keep = np.linspace(0, len(p0) - 1, min(count, len(p0))).round().astype(int)
    k = len(keep)
    points[:k] = np.concatenate([p0[keep], p1[keep]], axis=1)
    weight[:k] = 1.0
    return points, weight


def _uint8(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    return image if image.dtype == np.uint8 else np.clip(np.round(image * 255.0), 0, 255).astype(np.uint8)


def window_matches(images: np.ndarray, K: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """`pair_matches` of every consecutive pair of `images` `(T, H, W, 3)`: `(T - 1, count, 4)`
    points and `(T - 1, count)` weights."""
    out = [pair_matches(images[t - 1], images[t], K, count) for t in range(1, len(images))]
    return np.stack([p for p, _ in out]), np.stack([w for _, w in out])


def with_matches(batches, count: int):
    """Adds `matches` `(B, T - 1, count, 4)` and `match_weight` `(B, T - 1, count)` to each batch
    of `images` `(B, T, H, W, 3)` and `K` `(B, 3, 3)` (after augmentation, so flips and time
    reversal are matched as they are seen)."""
    for batch in batches:
        per = [window_matches(im, k, count) for im, k in zip(batch["images"], batch["K"])]
        yield {**batch, "matches": np.stack([p for p, _ in per]), "match_weight": np.stack([w for _, w in per])}
