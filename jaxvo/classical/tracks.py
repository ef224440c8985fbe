"""KLT feature tracks: Shi-Tomasi corners followed by pyramidal Lucas-Kanade, re-detected on demand.

The tracker is a pure step over an explicit state, `track(state, gray, cfg) -> (state, prev, cur)`:
the state holds the previous grey image and the points alive in it. When fewer than
`cfg.redetect_below` points are alive, corners are detected afresh in the previous image before
tracking, so every pair is a previous->current match of the same physical points. A track is
kept when LK converges in both directions and the forward-backward round trip returns within
`cfg.fb_max_px` (which drops occlusions and drift).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import cv2
import numpy as np


@dataclasses.dataclass(frozen=True)
class TrackConfig:
    """Corner detection and LK tracking settings (sizes in px at the processing resolution)."""

    features: int = 1000  # corners detected at most (goodFeaturesToTrack maxCorners)
    redetect_below: int = 300  # re-detect when fewer tracks are alive
    quality: float = 0.003  # corner quality relative to the strongest corner (low: texture-poor scenes)
    min_distance_px: float = 0.0  # between corners; 0: the image diagonal / 150, at least 3 px
    lk_window_px: int = 21  # LK window side
    lk_levels: int = 3  # LK pyramid levels above the base image
    fb_max_px: float = 1.0  # forward-backward round-trip error allowed


class TrackState(NamedTuple):
    """The tracker's state between frames.

    Attributes:
        gray: `(H, W)` uint8 previous grey image, or None before the first frame.
        points: `(P, 2)` float32 pixel coordinates (x, y) alive in `gray`.
    """

    gray: np.ndarray | None
    points: np.ndarray


def initial_state() -> TrackState:
    """The state before the first frame: no image, no points."""
    return TrackState(None, np.zeros((0, 2), np.float32))


def to_gray(image: np.ndarray) -> np.ndarray:
    """`(H, W, 3)` uint8 RGB (or `(H, W)` grey) -> `(H, W)` uint8 grey."""
    image = np.asarray(image)
    if image.ndim == 2:
        return np.ascontiguousarray(image, np.uint8)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"to_gray: expected (H, W, 3) RGB or (H, W) grey, got {image.shape}")
    return cv2.cvtColor(np.ascontiguousarray(image, np.uint8), cv2.COLOR_RGB2GRAY)


def detect(gray: np.ndarray, cfg: TrackConfig) -> np.ndarray:
    """Shi-Tomasi corners of `gray` `(H, W)` uint8 -> `(P, 2)` float32 (x, y), P <= cfg.features."""
    h, w = gray.shape
    dist = cfg.min_distance_px or max(3.0, float(np.hypot(h, w)) / 150.0)
    pts = cv2.goodFeaturesToTrack(gray, maxCorners=int(cfg.features), qualityLevel=cfg.quality, minDistance=dist,
                                  blockSize=3)
    return np.zeros((0, 2), np.float32) if pts is None else pts.reshape(-1, 2).astype(np.float32)


def _lk(a: np.ndarray, b: np.ndarray, pts: np.ndarray, cfg: TrackConfig) -> tuple[np.ndarray, np.ndarray]:
    """LK from image `a` to `b` -> (points in b `(P, 2)`, converged `(P,)` bool)."""
    win = (int(cfg.lk_window_px), int(cfg.lk_window_px))
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01)
    nxt, status, _ = cv2.calcOpticalFlowPyrLK(a, b, pts.reshape(-1, 1, 2), None, winSize=win,
                                              maxLevel=int(cfg.lk_levels), criteria=crit)
    if nxt is None:
        return np.zeros_like(pts), np.zeros(len(pts), bool)
    return nxt.reshape(-1, 2), status.reshape(-1).astype(bool)


def track(state: TrackState, gray: np.ndarray, cfg: TrackConfig) -> tuple[TrackState, np.ndarray, np.ndarray]:
    """Tracks the state's points into the next grey image.

    Args:
        state: the previous image and its live points (`initial_state()` before frame 0).
        gray: `(H, W)` uint8 the next image.
        cfg: tracker settings.

    Returns:
        `(state, prev, cur)`: the new state (`gray` and the points tracked into it), and the
        matched points `(P, 2)` float32 in the previous and the current image (`P = 0` on the
        first frame, or when nothing could be tracked).
    """
    gray = np.ascontiguousarray(gray, np.uint8)
    if gray.ndim != 2:
        raise ValueError(f"track: expected a (H, W) grey image, got {gray.shape}")
    empty = np.zeros((0, 2), np.float32)
    if state.gray is None:
        return TrackState(gray, detect(gray, cfg)), empty, empty
    if state.gray.shape != gray.shape:
        raise ValueError(f"track: image is {gray.shape}, the previous one {state.gray.shape}")
    pts = state.points
    if len(pts) < cfg.redetect_below:
        pts = detect(state.gray, cfg)
    if len(pts) == 0:
        return TrackState(gray, empty), empty, empty
    fwd, ok_f = _lk(state.gray, gray, pts, cfg)
    back, ok_b = _lk(gray, state.gray, fwd, cfg)
    h, w = gray.shape
    inside = (fwd[:, 0] >= 0) & (fwd[:, 0] <= w - 1) & (fwd[:, 1] >= 0) & (fwd[:, 1] <= h - 1)
    keep = ok_f & ok_b & inside & (np.linalg.norm(back - pts, axis=1) <= cfg.fb_max_px)
    prev, cur = pts[keep], fwd[keep].astype(np.float32)
    return TrackState(gray, cur), prev, cur
