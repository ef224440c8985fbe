"""NumPy pose conversions for the file formats: quaternions (TUM), 3x4 rows (KITTI), interpolation.

Poses are `T_world_cam` (camera-to-world) 4x4 float64 matrices; `T_a_b` maps points in frame
b into frame a. Quaternions are `(qx, qy, qz, qw)` as in TUM's `groundtruth.txt`.
"""

from __future__ import annotations

import numpy as np


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions.

    Args:
        q: `(..., 4)` quaternions `(qx, qy, qz, qw)` (normalised here).

    Returns:
        `(..., 3, 3)` float64 rotation matrices.
    """
    q = np.asarray(q, np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    R = np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        -1,
    )
    return R.reshape(q.shape[:-1] + (3, 3))


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternions `(qx, qy, qz, qw)` with `qw >= 0` of `(..., 3, 3)` rotation matrices."""
    R = np.asarray(R, np.float64)
    m = R.reshape(-1, 3, 3)
    out = np.empty((len(m), 4))
    for i, r in enumerate(m):
        tr = np.trace(r)
        if tr > 0:
            s = 2 * np.sqrt(tr + 1)
            out[i] = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4]
        else:
            k = int(np.argmax(np.diag(r)))
            a, b = (k + 1) % 3, (k + 2) % 3
            s = 2 * np.sqrt(1 + r[k, k] - r[a, a] - r[b, b])
            q = np.zeros(4)
            q[k] = s / 4
            q[a] = (r[a, k] + r[k, a]) / s
            q[b] = (r[b, k] + r[k, b]) / s
            q[3] = (r[b, a] - r[a, b]) / s
            out[i] = q
    out *= np.where(out[:, 3:] < 0, -1.0, 1.0)
    return out.reshape(R.shape[:-2] + (4,))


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
