"""Pinhole camera: pixel grid, back-projection with `K^-1` and projection with `K`.

Integer pixel coordinates are pixel centres (OpenCV, KITTI, TUM); `u` runs along the width
(x, right) and `v` along the height (y, down). Depth is z-depth in metres.
"""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from jaxvo.geometry.intrinsics import scale_intrinsics  # noqa: F401  (re-exported)

_MIN_DEPTH = 1e-3  # m; projected points closer than this count as behind the camera


def pixel_grid(height: int, width: int, dtype=jnp.float32) -> jax.Array:
    """Homogeneous pixel coordinates `(H, W, 3)` = `(u, v, 1)` at pixel centres."""
    v, u = jnp.meshgrid(jnp.arange(height, dtype=dtype), jnp.arange(width, dtype=dtype), indexing="ij")
    return jnp.stack([u, v, jnp.ones_like(u)], axis=-1)


def inverse_intrinsics(K: ArrayLike) -> jax.Array:
    """`K^-1` of `(..., 3, 3)` matrices in closed form (adjugate over determinant).

    Elementwise arithmetic instead of `jnp.linalg.inv`: on CPU that lowers to LAPACK custom
    calls (getrf, trsm), which a program loaded from a serialized executable cannot run before
    something else in the process has initialised LAPACK (`jaxvo.aot`); this one has none, and
    is exact for any invertible 3x3 matrix, not only pinhole ones.
    """
    K = jnp.asarray(K)
    chex.assert_shape(K, (..., 3, 3))
    (a, b, c), (d, e, f), (g, h, i) = (tuple(K[..., r, col] for col in range(3)) for r in range(3))
    cof = jnp.stack([
        jnp.stack([e * i - f * h, c * h - b * i, b * f - c * e], -1),
        jnp.stack([f * g - d * i, a * i - c * g, c * d - a * f], -1),
        jnp.stack([d * h - e * g, b * g - a * h, a * e - b * d], -1)], -2)  # adjugate
    det = a * (e * i - f * h) + b * (f * g - d * i) + c * (d * h - e * g)
    return cof / det[..., None, None]


def backproject(depth: ArrayLike, K: ArrayLike) -> jax.Array:
    """Camera-frame 3-D points of every pixel, `D(p) K^-1 p`.

    Args:
        depth: `(B, H, W, 1)` z-depth (m).
        K: `(B, 3, 3)` intrinsics (px).

    Returns:
        `(B, H, W, 3)` points `(x, y, z)` in the camera frame (m), `z == depth`.
    """
    depth, K = jnp.asarray(depth), jnp.asarray(K)
    chex.assert_rank([depth, K], [4, 3])
    _, h, w, _ = depth.shape
    rays = jnp.einsum("bij,hwj->bhwi", inverse_intrinsics(K), pixel_grid(h, w, depth.dtype))
    return rays * depth


def project(points: ArrayLike, K: ArrayLike) -> tuple[jax.Array, jax.Array]:
    """Pixel coordinates of camera-frame points, `p ~ K X`.

    Args:
        points: `(B, H, W, 3)` points in the camera frame (m).
        K: `(B, 3, 3)` intrinsics (px).

    Returns:
        `coords` `(B, H, W, 2)` pixel coordinates `(u, v)`, and `in_front` `(B, H, W, 1)`
        boolean, false where `z <= 1 mm` (there `coords` are finite but meaningless).
    """
    points, K = jnp.asarray(points), jnp.asarray(K)
    chex.assert_rank([points, K], [4, 3])
    p = jnp.einsum("bij,bhwj->bhwi", K, points)
    z = p[..., 2:3]
    in_front = z > _MIN_DEPTH
    # Guard the division so that neither the value nor any derivative is inf/NaN.
    safe_z = jnp.where(in_front, z, 1.0)
    return p[..., :2] / safe_z, in_front
