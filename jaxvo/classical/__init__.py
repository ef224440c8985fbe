"""Classical monocular VO: the baseline row of every table (NumPy/OpenCV, no JAX).

Public API:
    `relative_pose(pts_prev, pts_cur, K, ...)` -> `TwoView(T_prev_cur, inliers, failure)`:
        essential matrix (RANSAC) + recoverPose, unit translation (two_view.py).
    `TrackConfig`, `TrackState`, `track(state, gray, cfg)`: KLT tracks with re-detection (tracks.py).
    `BaselineConfig`, `vo_step(state, gray, K, cfg)`, `run_baseline(seq, cfg, out_dir=)`: the
        frame-to-frame baseline over a `jaxvo.data.Sequence`, writing poses and metrics like
        `jaxvo adapt` (baseline.py; command `jaxvo baseline`, docs/baseline.md).
"""

from jaxvo.classical.baseline import METHOD, BaselineConfig, VoState, initial_state, run_baseline, vo_step
from jaxvo.classical.tracks import TrackConfig, TrackState, detect, to_gray, track
from jaxvo.classical.two_view import FAILURES, TwoView, invert_opencv_pose, relative_pose

__all__ = [
    "FAILURES", "METHOD", "BaselineConfig", "TrackConfig", "TrackState", "TwoView", "VoState", "detect",
    "initial_state", "invert_opencv_pose", "relative_pose", "run_baseline", "to_gray", "track", "vo_step",
]
