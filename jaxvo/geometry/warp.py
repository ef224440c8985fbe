"""Inverse warping (view synthesis, Eq. 1): backproject -> transform -> project -> sample."""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from jaxvo.geometry import camera, sampling, se3

DEPTH_CLAMP = 1e-3  # m; depth is clamped before back-projection so gradients stay finite


def source_points(tgt_depth: ArrayLike, T_src_tgt: ArrayLike, K: ArrayLike) -> jax.Array:
    """Each target pixel's 3-D point in source-camera coordinates, `T_src_tgt D_tgt(p) K^-1 p`,
    `(B, H, W, 3)` (m); depth is clamped at 1 mm first. Shapes as `source_coords`."""
    points_tgt = camera.backproject(jnp.maximum(tgt_depth, DEPTH_CLAMP), K)
    return se3.transform_points(jnp.asarray(T_src_tgt)[:, None, None], points_tgt)


def source_coords(tgt_depth: ArrayLike, T_src_tgt: ArrayLike, K: ArrayLike) -> tuple[jax.Array, jax.Array]:
    """Where each target pixel lands in the source view, `p_src ~ K T_src_tgt D_tgt(p) K^-1 p`.

    Args:
        tgt_depth: `(B, H, W, 1)` z-depth of the target view (m).
        T_src_tgt: `(B, 4, 4)` transform from target-camera to source-camera coordinates.
        K: `(B, 3, 3)` intrinsics shared by both views (px).

    Returns:
        `coords` `(B, H, W, 2)` source pixel coordinates `(u, v)` and `in_front`
        `(B, H, W, 1)` boolean.
    """
    return camera.project(source_points(tgt_depth, T_src_tgt, K), K)


def inverse_warp(
    src_image: ArrayLike, tgt_depth: ArrayLike, T_src_tgt: ArrayLike, K: ArrayLike
) -> tuple[jax.Array, jax.Array]:
    """Synthesises the target view from the source image (Eq. 1).

    With the network's notation, target `I_t`, source `I_{t-1}`, `T_src_tgt = T^{t-1}_t`.

    Args:
        src_image: `(B, H, W, C)` source image.
        tgt_depth: `(B, H, W, 1)` z-depth of the target view (m).
        T_src_tgt: `(B, 4, 4)` target-to-source transform.
        K: `(B, 3, 3)` intrinsics (px).

    Returns:
        `warped` `(B, H, W, C)`, the source resampled into the target view (zeros where out of
        view), and `valid` `(B, H, W, 1)` float32 in {0, 1}: 1 where the point projects inside the
        source image and in front of the source camera.
    """
    src_image = jnp.asarray(src_image)
    chex.assert_rank([src_image, tgt_depth, T_src_tgt, K], [4, 4, 3, 3])
    chex.assert_equal_shape_prefix([src_image, tgt_depth], 3)
    coords, in_front = source_coords(tgt_depth, T_src_tgt, K)
    warped, inside = sampling.bilinear_sample(src_image, coords)
    valid = (inside & in_front).astype(src_image.dtype)
    return warped * valid, valid
