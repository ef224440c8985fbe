"""NumPy pose conversions for the file formats: quaternions (TUM), 3x4 rows (KITTI), interpolation.

Poses are `T_world_cam` (camera-to-world) 4x4 float64 matrices; `T_a_b` maps points in frame
b into frame a. Quaternions are `(qx, qy, qz, qw)` as in TUM's `groundtruth.txt`.
"""

from __future__ import annotations

import numpy as np

from jaxvo.eval.formats import quat_to_rotation, rotation_to_quat


# The quaternion <-> rotation conversions are the evaluation package's (vectorised, NumPy-only),
# under the names the loaders use.
quat_to_matrix = quat_to_rotation
matrix_to_quat = rotation_to_quat


def slerp(q0: np.ndarray, q1: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Spherical interpolation between `(..., 4)` quaternions by weights `(...,)` in [0, 1]."""
    q0, q1 = np.asarray(q0, np.float64), np.asarray(q1, np.float64)
    dot = np.sum(q0 * q1, -1)
    q1 = np.where(dot[..., None] < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1, 1))
    sin = np.sin(theta)
    small = sin < 1e-8
    w = np.asarray(w, np.float64)
    a = np.where(small, 1 - w, np.sin((1 - w) * theta) / np.where(small, 1, sin))
    b = np.where(small, w, np.sin(w * theta) / np.where(small, 1, sin))
    q = a[..., None] * q0 + b[..., None] * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def from_rt(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """`(..., 4, 4)` poses from `(..., 3, 3)` rotations and `(..., 3)` translations."""
    R, t = np.asarray(R, np.float64), np.asarray(t, np.float64)
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1
    return T


def inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of `(..., 4, 4)` rigid transforms."""
    R = np.swapaxes(T[..., :3, :3], -1, -2)
    return from_rt(R, -(R @ T[..., :3, 3, None])[..., 0])


def interpolate(stamps: np.ndarray, t: np.ndarray, q: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Poses at `query` times: linear in translation, slerp in rotation.

    Args:
        stamps: `(M,)` increasing sample times (s).
        t: `(M, 3)` translations.
        q: `(M, 4)` quaternions `(qx, qy, qz, qw)`.
        query: `(T,)` times within `[stamps[0], stamps[-1]]`.

    Returns:
        `(T, 4, 4)` float64 poses.
    """
    i = np.clip(np.searchsorted(stamps, query, side="right") - 1, 0, len(stamps) - 2)
    span = stamps[i + 1] - stamps[i]
    w = np.clip((query - stamps[i]) / np.where(span > 0, span, 1), 0, 1)
    trans = t[i] * (1 - w[:, None]) + t[i + 1] * w[:, None]
    return from_rt(quat_to_matrix(slerp(q[i], q[i + 1], w)), trans)
