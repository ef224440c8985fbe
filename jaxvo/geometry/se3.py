"""Rigid transforms: Euler angles + translation <-> SE(3), compose, inverse.

Convention, stated once for all of jaxvo: `T_a_b` is a `(..., 4, 4)` homogeneous matrix that
maps points expressed in frame `b` into frame `a`, `p_a = T_a_b @ p_b`. Hence
`T_a_c = T_a_b @ T_b_c` and `inverse(T_a_b) = T_b_a`. Trajectories are `T_world_cam`
(camera-to-world), as KITTI's poses/XX.txt; the network predicts `T_prev_cur` (Eq. 1's
`T^{t-1}_t`, mapping points of frame t into frame t-1).

Pose vectors are `(*, 6)` = `(rx, ry, rz, tx, ty, tz)`: angles in radians, translation in
metres, rotation `R = Rz(rz) @ Ry(ry) @ Rx(rx)` (intrinsic z-y'-x'', i.e. roll about x is
applied first to a point). Everything here is smooth, so gradients of any order are finite at
zero motion.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike


def euler_to_matrix(angles: ArrayLike) -> jax.Array:
    """Rotation matrices from Euler angles.

    Args:
        angles: `(..., 3)` angles `(rx, ry, rz)` in radians.

    Returns:
        `(..., 3, 3)` rotation `Rz(rz) @ Ry(ry) @ Rx(rx)`.
    """
    angles = jnp.asarray(angles)
    cx, cy, cz = (jnp.cos(angles[..., i]) for i in range(3))
    sx, sy, sz = (jnp.sin(angles[..., i]) for i in range(3))
    rows = [
        [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
        [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
        [-sy, cy * sx, cy * cx],
    ]
    return jnp.stack([jnp.stack(r, axis=-1) for r in rows], axis=-2)


def matrix_to_euler(R: ArrayLike) -> jax.Array:
    """Euler angles `(rx, ry, rz)` of rotation matrices (inverse of `euler_to_matrix`).

    Valid for `|ry| < pi / 2` (away from gimbal lock); used by tests and trajectory tools,
    never inside a loss.

    Args:
        R: `(..., 3, 3)` rotation matrices.

    Returns:
        `(..., 3)` angles in radians.
    """
    R = jnp.asarray(R)
    rx = jnp.arctan2(R[..., 2, 1], R[..., 2, 2])
    ry = jnp.arcsin(jnp.clip(-R[..., 2, 0], -1.0, 1.0))
    rz = jnp.arctan2(R[..., 1, 0], R[..., 0, 0])
    return jnp.stack([rx, ry, rz], axis=-1)


def from_rotation_translation(R: ArrayLike, t: ArrayLike) -> jax.Array:
    """Homogeneous `(..., 4, 4)` transform from `(..., 3, 3)` rotation and `(..., 3)` translation."""
    R, t = jnp.asarray(R), jnp.asarray(t)
    top = jnp.concatenate([R, t[..., :, None]], axis=-1)
    bottom = jnp.broadcast_to(jnp.array([0.0, 0.0, 0.0, 1.0], R.dtype), top.shape[:-2] + (1, 4))
    return jnp.concatenate([top, bottom], axis=-2)


def pose_vec_to_matrix(vec: ArrayLike) -> jax.Array:
    """SE(3) matrices from pose vectors.

    Args:
        vec: `(..., 6)` pose `(rx, ry, rz, tx, ty, tz)` (rad, m).

    Returns:
        `(..., 4, 4)` transform `[[R, t], [0, 1]]` with `R = euler_to_matrix(vec[..., :3])`.
    """
    vec = jnp.asarray(vec)
    return from_rotation_translation(euler_to_matrix(vec[..., :3]), vec[..., 3:])


def matrix_to_pose_vec(T: ArrayLike) -> jax.Array:
    """Pose vectors `(..., 6)` of `(..., 4, 4)` transforms (inverse of `pose_vec_to_matrix`)."""
    T = jnp.asarray(T)
    return jnp.concatenate([matrix_to_euler(T[..., :3, :3]), T[..., :3, 3]], axis=-1)


def compose(T_a_b: ArrayLike, T_b_c: ArrayLike) -> jax.Array:
    """`T_a_c = T_a_b @ T_b_c` for `(..., 4, 4)` transforms."""
    return jnp.matmul(jnp.asarray(T_a_b), jnp.asarray(T_b_c))


def inverse(T_a_b: ArrayLike) -> jax.Array:
    """`T_b_a` for `(..., 4, 4)` rigid transforms, in closed form `[[R^T, -R^T t], [0, 1]]`."""
    T_a_b = jnp.asarray(T_a_b)
    R_t = jnp.swapaxes(T_a_b[..., :3, :3], -1, -2)
    t = T_a_b[..., :3, 3]
    return from_rotation_translation(R_t, -jnp.einsum("...ij,...j->...i", R_t, t))


def transform_points(T_a_b: ArrayLike, points_b: ArrayLike) -> jax.Array:
    """Map points `(..., 3)` in frame b into frame a with `T_a_b` `(..., 4, 4)` (broadcast)."""
    T_a_b, points_b = jnp.asarray(T_a_b), jnp.asarray(points_b)
    R, t = T_a_b[..., :3, :3], T_a_b[..., :3, 3]
    return jnp.einsum("...ij,...j->...i", R, points_b) + t
