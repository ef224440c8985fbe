"""The classical monocular VO baseline over a sequence: KLT tracks -> E (RANSAC) -> recoverPose.

Frame to frame: the tracker (`tracks.py`) matches points of frame t-1 in frame t, and
`two_view.relative_pose` turns the matches into `T_prev_cur` with a unit translation. Poses are
chained like `jaxvo adapt`'s, `T_world_t = T_world_{t-1} @ T_prev_cur`, from `T_world_0 = I`,
and written to `poses_kitti.txt` / `poses_tum.txt` as they are estimated. A pair that fails
(too few tracks, no parallax, no single essential matrix, too few cheirality inliers) repeats
the last relative motion (identity before the first success) and is counted in `failed_frames`
with its reason. Every step has length 1, so the trajectory's only scale is the evaluation's
global scale alignment (`align="scale"`, as for the learned model's monocular estimates).

No JAX: a sequence with ground truth is evaluated by `jaxvo.eval.sequence.evaluate_sequence`,
the same protocol choice as `jaxvo adapt`.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np

from jaxvo.classical import tracks, two_view

METHOD = "klt+essential"


@dataclasses.dataclass(frozen=True)
class BaselineConfig:
    """Settings of the classical baseline (px at the processing resolution)."""

    size: tuple[int, int] | None = None  # (H, W) px to process at; None: native resolution
    klt: tracks.TrackConfig = tracks.TrackConfig()  # corners, re-detection, LK tracking
    estimator: str = "magsac"  # findEssentialMat's: 'magsac' (MAGSAC++), 'ransac', 'lmeds'
    ransac_px: float = 0.5  # RANSAC threshold: distance to the epipolar line
    prob: float = 0.999  # RANSAC confidence
    min_points: int = 8  # fewer tracked matches fail the pair
    min_inliers: int = 8  # fewer recoverPose (cheirality) inliers fail the pair
    min_inlier_ratio: float = 0.5  # so does a smaller fraction of the RANSAC inliers
    max_depth: float = 1000.0  # cheirality inliers lie nearer than this (units of the unit baseline)
    min_flow_px: float = 0.5  # a smaller median flow fails the pair (no parallax)


class VoState(NamedTuple):
    """State between frames: the tracker's (`klt`) and the last relative motion `(4, 4)` (repeated on failure)."""

    klt: tracks.TrackState
    last_rel: np.ndarray


def initial_state() -> VoState:
    """Before frame 0: no tracks, last motion the identity."""
    return VoState(tracks.initial_state(), np.eye(4))


def vo_step(state: VoState, gray: np.ndarray, K: np.ndarray, cfg: BaselineConfig) -> tuple[VoState, np.ndarray, two_view.TwoView]:
    """One frame of the baseline.

    Args:
        state: from `initial_state()` or the previous step.
        gray: `(H, W)` uint8 the next frame at the processing resolution.
        K: `(3, 3)` intrinsics (px) at that resolution.
        cfg: settings.

    Returns:
        `(state, T_prev_cur (4, 4), result)`: on frame 0 `T_prev_cur` is the identity and
        `result` None; on a failed pair `T_prev_cur` is the last relative motion and
        `result.failure` names why.
    """
    first = state.klt.gray is None
    track_state, prev, cur = tracks.track(state.klt, gray, cfg.klt)
    if first:
        return VoState(track_state, state.last_rel), np.eye(4), None
    res = two_view.relative_pose(prev, cur, K, estimator=cfg.estimator, ransac_px=cfg.ransac_px, prob=cfg.prob,
                                 min_points=cfg.min_points, min_inliers=cfg.min_inliers,
                                 min_inlier_ratio=cfg.min_inlier_ratio, min_flow_px=cfg.min_flow_px,
                                 max_depth=cfg.max_depth)
    rel = state.last_rel if res.T_prev_cur is None else res.T_prev_cur
    return VoState(track_state, rel), rel, res


def _frames(seq, size: tuple[int, int]):
    """Grey frames of `seq` at `size` (H, W), in order (INTER_AREA when shrinking, like data/windows.py)."""
    for i in range(seq.num_frames):
        g = tracks.to_gray(seq.load_image(i))
        if g.shape != size:
            shrink = size[0] < g.shape[0] or size[1] < g.shape[1]
            g = cv2.resize(g, (size[1], size[0]), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
        yield g


def run_baseline(seq, cfg: BaselineConfig, *, out_dir: str | os.PathLike, progress: bool = True,
                 info: dict | None = None) -> dict:
    """Runs the classical baseline over `seq`, writing poses as they are estimated.

    Args:
        seq: a `jaxvo.data.Sequence` (at least 2 frames).
        cfg: settings (`cfg.size` None: the sequence's native resolution).
        out_dir: where `poses_kitti.txt`, `poses_tum.txt` (flushed per pose) and `metrics.json`
            are written.
        progress: show a tqdm bar (stderr).
        info: extra JSON-ready entries for the metrics.

    Returns:
        the metrics dict also written to `metrics.json`: `frames`, `fps` (frames per second of
        wall time, loading included), `wall_s`, `step_ms`, `failed_frames`, `failures` (per
        reason), `tracks_mean`, `inliers_mean`, `resolution` ('native' or 'explicit'), `size`,
        `native_size`, the settings, and with ground truth `eval` plus its headline numbers
        (`t_err`, `r_err` or `rpe_trans_rmse`, `ate_rmse`), `align` and `protocol`, exactly as
        `jaxvo adapt` reports them; when the trajectory cannot be evaluated (every frame failed,
        so it never moves and has no scale) those are NaN (`null`) and `eval_error` says why.
    """
    from tqdm import tqdm

    from jaxvo.data import prefetch, scaled_K
    from jaxvo.eval import TrajectoryWriter, to_json

    if seq.num_frames < 2:
        raise ValueError(f"sequence {seq.name}: {seq.num_frames} frame(s); two-view VO needs at least 2")
    native = tuple(seq.image_size)
    size = native if cfg.size is None else tuple(int(s) for s in cfg.size)
    if len(size) != 2 or min(size) < 16:
        raise ValueError(f"size {size}: expected (H, W) of at least 16x16 px")
    K = scaled_K(seq.K, native, size).astype(np.float64)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stamps = np.asarray(seq.stamps, np.float64)

    state = initial_state()
    T_w = np.eye(4)
    poses = []
    failures = {name: 0 for name in two_view.FAILURES}
    n_tracks, n_inliers, step_s = [], [], []
    t_start = time.perf_counter()
    with TrajectoryWriter(out_dir / "poses_kitti.txt", out_dir / "poses_tum.txt") as writer, \
            prefetch(_frames(seq, size), 4) as frames, \
            tqdm(total=seq.num_frames, unit="frame", desc="baseline", disable=not progress) as bar:
        for i, gray in enumerate(frames):
            t0 = time.perf_counter()
            state, rel, res = vo_step(state, gray, K, cfg)
            step_s.append(time.perf_counter() - t0)
            if res is not None:
                n_tracks.append(len(state.klt.points))
                n_inliers.append(res.inliers)
                if res.failure is not None:
                    failures[res.failure] += 1
            T_w = T_w @ rel
            poses.append(T_w)
            writer.write(T_w, stamps[i])
            bar.update(1)
            if i % 10 == 0 and n_tracks:
                bar.set_postfix(tracks=n_tracks[-1], failed=sum(failures.values()))
    wall_s = time.perf_counter() - t_start

    metrics: dict = {
        "sequence": seq.name, "kind": seq.kind, "gt_format": seq.gt_format, "method": METHOD, "frames": len(poses),
        "fps": len(poses) / max(wall_s, 1e-9), "wall_s": wall_s, "step_ms": 1e3 * float(np.median(step_s[1:] or [0.0])),
        "failed_frames": sum(failures.values()), "failures": failures,
        "tracks_mean": float(np.mean(n_tracks)) if n_tracks else 0.0,
        "inliers_mean": float(np.mean(n_inliers)) if n_inliers else 0.0,
        "resolution": "native" if cfg.size is None else "explicit", "size": list(size), "native_size": list(native),
        "features": cfg.klt.features, "redetect_below": cfg.klt.redetect_below, "estimator": cfg.estimator,
        "ransac_px": cfg.ransac_px, "min_inliers": cfg.min_inliers, "min_inlier_ratio": cfg.min_inlier_ratio,
        "min_flow_px": cfg.min_flow_px, "max_depth": cfg.max_depth, "opencv": cv2.__version__, **(info or {}),
    }
    if seq.gt_poses is not None:
        from jaxvo.eval.sequence import evaluate_sequence, headline, headline_keys  # as `jaxvo adapt`

        try:
            result = evaluate_sequence(seq, np.stack(poses))
        except ValueError as e:  # e.g. every frame failed: a trajectory that never moves has no scale
            keys = dict.fromkeys(headline_keys(seq.gt_format) + ("ate_rmse",))
            metrics.update({k: float("nan") for k in keys}, align=None, protocol=None, eval_error=str(e))
        else:
            metrics.update(headline(result))
            metrics["eval"] = result
    (out_dir / "metrics.json").write_text(to_json(metrics) + "\n")
    return metrics
