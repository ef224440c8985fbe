"""NumPy rigid transforms: inverse, chaining, rotation angle, quaternions, interpolation.

The one pose layer of jaxvo outside `jit` (the differentiable SE(3) of the networks is
`jaxvo.geometry.se3`). Poses are 4x4 float64 matrices; `T_a_b` maps points in frame b into
frame a; trajectories are camera-to-world `T_world_cam`, `(T, 4, 4)`. Quaternions are
`(qx, qy, qz, qw)`, scalar last, as in TUM's `groundtruth.txt`. The networks predict
`T_prev_cur` (points in frame t into frame t-1), so a trajectory is the chain
`T_w_t = T_w_{t-1} @ T_prev_cur` from `T_w_0 = I`.
"""

from __future__ import annotations

import numpy as np


def from_rt(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """`(..., 4, 4)` poses from `(..., 3, 3)` rotations and `(..., 3)` translations."""
    R, t = np.asarray(R, np.float64), np.asarray(t, np.float64)
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1
    return T


def inverse(poses: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms, `inv([R | t]) = [R^T | -R^T t]`.

    Args:
      poses: `(..., 4, 4)` rigid transforms.

    Returns:
      `(..., 4, 4)` inverses.
    """
    poses = np.asarray(poses, dtype=np.float64)
    out = np.zeros_like(poses)
    r_t = np.swapaxes(poses[..., :3, :3], -1, -2)
    out[..., :3, :3] = r_t
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", r_t, poses[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def check_poses(poses: np.ndarray, name: str = "poses") -> np.ndarray:
    """Returns poses as float64 `(T, 4, 4)` or raises ValueError."""
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise ValueError(f"{name} must have shape (T, 4, 4), got {poses.shape}")
    return poses


def nearest_rigid(T: np.ndarray) -> np.ndarray:
    """`(..., 4, 4)` float64 rigid transforms whose rotation is the rotation nearest to the top-left
    block of `T` (in the Frobenius norm: `U V^T` of its SVD, the sign of the smallest singular
    direction flipped where `det(U V^T) < 0`); translation and bottom row as given.

    A float32 rotation (a network's, a Gauss-Newton refinement's composed increments) is
    orthonormal only to about 1e-6, and a trajectory chained from 600 of them drifts off SO(3)
    by 0.1-0.2 % (its determinant), enough to move the devkit's r_err, which reads the rotation
    angle from the trace, by a few tenths of a degree per 100 m.
    """
    T = np.array(T, dtype=np.float64)
    U, _, Vt = np.linalg.svd(T[..., :3, :3])
    d = np.sign(np.linalg.det(U @ Vt))
    U[..., :, 2] *= d[..., None]
    T[..., :3, :3] = U @ Vt
    return T


def chain_relative(T_prev_cur: np.ndarray, T_w_0: np.ndarray | None = None) -> np.ndarray:
    """Chains relative poses into a trajectory, `T_w_t = T_w_{t-1} @ T_prev_cur[t-1]`, each
    relative rotation first made orthonormal in float64 (`nearest_rigid`), so that the chain
    stays on SE(3) however many float32 poses it composes.

    Args:
      T_prev_cur: `(T - 1, 4, 4)`; entry t-1 maps points in frame t into frame t-1.
      T_w_0: `(4, 4)` pose of the first frame; identity when None.

    Returns:
      `(T, 4, 4)` camera-to-world poses `T_w_t`, the first being `T_w_0`.
    """
    rel = nearest_rigid(np.asarray(T_prev_cur, dtype=np.float64).reshape(-1, 4, 4))
    out = np.empty((len(rel) + 1, 4, 4))
    out[0] = np.eye(4) if T_w_0 is None else np.asarray(T_w_0, dtype=np.float64)
    for t in range(len(rel)):
        out[t + 1] = out[t] @ rel[t]
    return out


def relative_poses(T_w_c: np.ndarray) -> np.ndarray:
    """Relative poses between consecutive frames, the inverse of `chain_relative`.

    Args:
      T_w_c: `(T, 4, 4)` camera-to-world poses.

    Returns:
      `(T - 1, 4, 4)` poses `T_prev_cur = inv(T_w_{t-1}) @ T_w_t`.
    """
    T_w_c = check_poses(T_w_c)
    return inverse(T_w_c[:-1]) @ T_w_c[1:]


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Rotation angle `arccos(clip((trace(R) - 1) / 2, -1, 1))` in radians.

    Args:
      R: `(..., 3, 3)` rotation matrices (or the top-left block of `(..., 4, 4)` poses).

    Returns:
      `(...)` angles in [0, pi].
    """
    R = np.asarray(R, dtype=np.float64)
    trace = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    return np.arccos(np.clip(0.5 * (trace - 1.0), -1.0, 1.0))


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices from unit quaternions (normalised here).

    Args:
      q: `(..., 4)` quaternions `(qx, qy, qz, qw)`, not necessarily unit.

    Returns:
      `(..., 3, 3)` rotation matrices.
    """
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    r = np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    )
    return r.reshape(q.shape[:-1] + (3, 3))


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternions `(qx, qy, qz, qw)` with `qw >= 0` from rotation matrices.

    Uses the largest-pivot (Shepperd) branch per matrix so it is accurate for all angles.

    Args:
      r: `(..., 3, 3)` rotation matrices.

    Returns:
      `(..., 4)` unit quaternions, scalar last.
    """
    r = np.asarray(r, dtype=np.float64)
    flat = r.reshape(-1, 3, 3)
    m00, m11, m22 = flat[:, 0, 0], flat[:, 1, 1], flat[:, 2, 2]
    # Candidates 4*q_k^2 for k = w, x, y, z; pick the largest to divide by.
    diag = np.stack(
        [1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22],
        axis=-1,
    )
    k = np.argmax(diag, axis=-1)
    s = 2.0 * np.sqrt(np.maximum(diag[np.arange(len(k)), k], 1e-300))
    d21 = flat[:, 2, 1] - flat[:, 1, 2]
    d02 = flat[:, 0, 2] - flat[:, 2, 0]
    d10 = flat[:, 1, 0] - flat[:, 0, 1]
    s01 = flat[:, 0, 1] + flat[:, 1, 0]
    s02 = flat[:, 0, 2] + flat[:, 2, 0]
    s12 = flat[:, 1, 2] + flat[:, 2, 1]
    q = np.empty((len(k), 4))
    cases = [
        (0, np.stack([d21 / s, d02 / s, d10 / s, s / 4], -1)),
        (1, np.stack([s / 4, s01 / s, s02 / s, d21 / s], -1)),
        (2, np.stack([s01 / s, s / 4, s12 / s, d02 / s], -1)),
        (3, np.stack([s02 / s, s12 / s, s / 4, d10 / s], -1)),
    ]
    for idx, val in cases:
        q[k == idx] = val[k == idx]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q[q[:, 3] < 0] *= -1
    return q.reshape(r.shape[:-2] + (4,))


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
