"""Trajectories from relative poses, and their alignment to ground truth (NumPy).

Conventions: a pose is a 4x4 camera-to-world `T_world_cam`; `T_a_b` maps points in frame b into
frame a. The networks predict `T_prev_cur` (points in frame t into frame t-1), so the
trajectory is the chain `T_w_t = T_w_{t-1} @ T_prev_cur` from `T_w_0 = I`.

Alignment modes (docs/eval.md, "Alignment"). Monocular VO has no metric scale, so each metric is
computed after one of these, and the report states which and the scale found:

| mode         | similarity applied to the estimate                                       |
|--------------|--------------------------------------------------------------------------|
| `none`       | identity (metric-scale estimates)                                        |
| `scale`      | least-squares scale `s = sum(g . p) / sum(p . p)` (the paper's default)  |
| `scale_7dof` | the scale `c` of the Umeyama Sim(3) fit, applied alone                   |
| `7dof`       | full Umeyama Sim(3): rotation, translation and scale                     |
| `6dof`       | Umeyama SE(3), no scale                                                  |

`scale` and `scale_7dof` are computed from positions re-anchored at the first frame (both
trajectories expressed relative to their first pose); the estimate is then scaled about its
first pose and placed on the ground truth's first pose. The Umeyama fits of `6dof` and `7dof`
are unchanged by re-anchoring (they are equivariant), so they use the positions directly.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxvo.poses.se3 import check_poses, inverse

ALIGN_MODES = ("none", "scale", "scale_7dof", "7dof", "6dof")


class Similarity(NamedTuple):
    """A similarity `x -> scale * R @ x + t` in Sim(3).

    Attributes:
      scale: positive float.
      rotation: `(3, 3)` rotation matrix.
      translation: `(3,)` translation.
    """

    scale: float
    rotation: np.ndarray
    translation: np.ndarray


def identity_similarity() -> Similarity:
    """The identity similarity."""
    return Similarity(1.0, np.eye(3), np.zeros(3))


def umeyama(x: np.ndarray, y: np.ndarray, *, with_scale: bool = True) -> Similarity:
    """Least-squares similarity `y ~ c R x + t` (Umeyama 1991, Eqs. 40-42).

    Args:
      x: `(N, 3)` source points (the estimate's positions).
      y: `(N, 3)` target points (ground truth positions).
      with_scale: fit the scale `c`; otherwise `c = 1` (SE(3), Horn's method as in TUM's
        `evaluate_ate.py`).

    Returns:
      `Similarity(c, R, t)`.

    Raises:
      ValueError: fewer than 3 points, mismatched shapes, or (with scale) all x coincide.
    """
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"umeyama needs two (N, 3) arrays, got {x.shape} and {y.shape}")
    if len(x) < 3:
        raise ValueError(f"alignment needs at least 3 corresponding positions, got {len(x)}")
    mu_x, mu_y = x.mean(0), y.mean(0)
    xc, yc = x - mu_x, y - mu_y
    sigma_x2 = np.mean(np.sum(xc * xc, axis=1))
    cov = yc.T @ xc / len(x)
    u, d, vt = np.linalg.svd(cov)
    s = np.ones(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[2] = -1.0
    rot = (u * s) @ vt
    if with_scale:
        if sigma_x2 <= 0:
            raise ValueError("cannot fit a scale: all estimated positions coincide")
        c = float(np.sum(d * s) / sigma_x2)
    else:
        c = 1.0
    return Similarity(c, rot, mu_y - c * rot @ mu_x)


def least_squares_scale(p: np.ndarray, g: np.ndarray) -> float:
    """Global scale `s = sum(g . p) / sum(p . p)` minimising `sum ||s p - g||^2`.

    Args:
      p: `(N, 3)` estimated positions.
      g: `(N, 3)` ground-truth positions.

    Returns:
      The scale; raises ValueError when all `p` are zero (nothing to scale).
    """
    p, g = np.asarray(p, dtype=np.float64), np.asarray(g, dtype=np.float64)
    denom = float(np.sum(p * p))
    if denom <= 0:
        raise ValueError("cannot fit a scale: the estimate does not move")
    return float(np.sum(g * p) / denom)


def apply_similarity(poses: np.ndarray, sim: Similarity) -> np.ndarray:
    """Applies a similarity to poses: translation scaled by `c`, then left-multiplied by `[R|t]`.

    Args:
      poses: `(T, 4, 4)` camera-to-world poses.
      sim: the similarity.

    Returns:
      `(T, 4, 4)` poses `[R R_i | c R t_i + t]`.
    """
    poses = check_poses(poses)
    out = poses.copy()
    out[:, :3, :3] = sim.rotation @ poses[:, :3, :3]
    out[:, :3, 3] = sim.scale * poses[:, :3, 3] @ sim.rotation.T + sim.translation
    return out


def fit_alignment(est: np.ndarray, gt: np.ndarray, mode: str) -> Similarity:
    """Fits the similarity of an alignment mode from corresponding poses.

    Args:
      est: `(N, 4, 4)` estimated poses, associated one-to-one with `gt`.
      gt: `(N, 4, 4)` ground-truth poses.
      mode: one of `ALIGN_MODES`.

    Returns:
      The `Similarity` mapping the estimate onto the ground truth (`scale` is the scale found).
    """
    est, gt = check_poses(est, "estimate"), check_poses(gt, "ground truth")
    if len(est) != len(gt):
        raise ValueError(f"alignment needs corresponding poses, got {len(est)} and {len(gt)}")
    if mode not in ALIGN_MODES:
        raise ValueError(f"unknown alignment mode {mode!r} (expected one of {ALIGN_MODES})")
    if mode == "none":
        return identity_similarity()
    if mode in ("6dof", "7dof"):
        return umeyama(est[:, :3, 3], gt[:, :3, 3], with_scale=mode == "7dof")
    # Scale-only modes: positions relative to the first pose of each trajectory.
    p = (inverse(est[0]) @ est)[:, :3, 3]
    g = (inverse(gt[0]) @ gt)[:, :3, 3]
    c = least_squares_scale(p, g) if mode == "scale" else umeyama(p, g).scale
    # x -> G0 . scale_c . inv(E0) x, written as a similarity on world positions.
    rot = gt[0, :3, :3] @ est[0, :3, :3].T
    return Similarity(c, rot, gt[0, :3, 3] - c * rot @ est[0, :3, 3])


def align(est: np.ndarray, gt: np.ndarray, mode: str) -> tuple[np.ndarray, Similarity]:
    """Aligns an estimated trajectory to ground truth (docs/eval.md, "Alignment").

    Args:
      est: `(N, 4, 4)` estimated poses, associated one-to-one with `gt`.
      gt: `(N, 4, 4)` ground-truth poses.
      mode: one of `ALIGN_MODES`.

    Returns:
      `(aligned (N, 4, 4), similarity)`.
    """
    sim = fit_alignment(est, gt, mode)
    return apply_similarity(est, sim), sim
