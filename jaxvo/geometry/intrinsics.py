"""Pinhole intrinsics for resized images (array-library agnostic: NumPy or jax.numpy).

Pixel convention (OpenCV, KITTI, TUM): integer coordinates are pixel centres, so the image
spans [-0.5, W - 0.5] in x. `cv2.resize` maps centres by `x_dst = (x_src + 0.5) * s - 0.5`,
hence the principal point moves by the same rule and the focal length scales by `s`.
This module imports neither JAX nor OpenCV so that the JAX-free loaders can use it.
"""

from __future__ import annotations


def scale_intrinsics(K, sx: float, sy: float):
    """Intrinsics of an image resized by factors `(sx, sy)` = (W_new / W, H_new / H).

    Args:
        K: `(..., 3, 3)` intrinsics `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]` (px).
        sx: horizontal scale factor, new width over old width.
        sy: vertical scale factor, new height over old height.

    Returns:
        `(..., 3, 3)` intrinsics of the resized image, same array type as `K`.
    """
    # Row 0 scales x, row 1 scales y; the +0.5/-0.5 keeps the pixel-centre convention.
    fx, fy = K[..., 0, 0] * sx, K[..., 1, 1] * sy
    cx, cy = (K[..., 0, 2] + 0.5) * sx - 0.5, (K[..., 1, 2] + 0.5) * sy - 0.5
    skew = K[..., 0, 1] * sx
    zero, one = 0.0 * fx, 0.0 * fx + 1.0
    rows = [[fx, skew, cx], [zero, fy, cy], [zero, zero, one]]
    if hasattr(K, "at"):  # jax.Array
        import jax.numpy as xp
    else:
        import numpy as xp
    return xp.stack([xp.stack(r, axis=-1) for r in rows], axis=-2).astype(K.dtype)
