"""Differentiable bilinear sampling of images at real-valued pixel coordinates."""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike


def _neighbours(image: jax.Array, coords: jax.Array):
    """The four neighbours of each `coords` `(u, v)` in `image` `(B, H, W, C)`, as `(values
    (B, H', W', C), in_image (B, H', W') bool)` in the order `(u0, v0), (u0 + 1, v0), (u0, v0 + 1),
    (u0 + 1, v0 + 1)`; the fractional offsets `du, dv` `(B, H', W')` and `inside`
    `(B, H', W', 1)` (all four neighbours in the image, to 1e-3 px)."""
    chex.assert_rank([image, coords], 4)
    b, h, w, c = image.shape
    u, v = coords[..., 0], coords[..., 1]
    u0, v0 = jnp.floor(u), jnp.floor(v)
    flat = image.reshape(b, h * w, c)

    def corner(ui, vi):
        ok = (ui >= 0) & (ui <= w - 1) & (vi >= 0) & (vi <= h - 1)
        idx = (jnp.clip(vi, 0, h - 1) * w + jnp.clip(ui, 0, w - 1)).astype(jnp.int32)
        return jnp.take_along_axis(flat, idx.reshape(b, -1, 1), axis=1).reshape(*idx.shape, c), ok

    # A tolerance of 1e-3 px keeps border pixels valid under float round-off (identity warps).
    tol = 1e-3
    inside = (u >= -tol) & (u <= w - 1 + tol) & (v >= -tol) & (v <= h - 1 + tol)
    corners = [corner(u0, v0), corner(u0 + 1, v0), corner(u0, v0 + 1), corner(u0 + 1, v0 + 1)]
    return corners, u - u0, v - v0, inside[..., None]


def bilinear_sample(image: ArrayLike, coords: ArrayLike) -> tuple[jax.Array, jax.Array]:
    """Samples `image` at `coords` with bilinear interpolation and zero padding.

    Matches `cv2.remap(image, u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)`:
    neighbours outside the image contribute zero. Differentiable in `image` and `coords`.

    Args:
        image: `(B, H, W, C)` image.
        coords: `(B, H', W', 2)` pixel coordinates `(u, v)`; integers are pixel centres.

    Returns:
        `sampled` `(B, H', W', C)`, and `inside` `(B, H', W', 1)` boolean, true where all four
        neighbours lie in the image (`0 <= u <= W - 1` and `0 <= v <= H - 1`, to 1e-3 px).
    """
    corners, du, dv, inside = _neighbours(jnp.asarray(image), jnp.asarray(coords))
    weights = ((1 - du) * (1 - dv), du * (1 - dv), (1 - du) * dv, du * dv)
    t00, t10, t01, t11 = (vals * (weight * ok)[..., None] for (vals, ok), weight in zip(corners, weights))
    sampled = t00 + t10 + t01 + t11
    return sampled, inside


def bilinear_sample_with_gradient(image: ArrayLike, coords: ArrayLike) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """`bilinear_sample` and its derivatives in `u` and `v`, in closed form.

    The derivative of the bilinear interpolant (zero padding included) is what autodiff gives
    for `bilinear_sample` (the floor has zero derivative): for `d/du`, the differences of the
    right and left neighbours weighted by `1 - dv` and `dv`; likewise for `d/dv`.

    Returns:
        `sampled`, `d_du`, `d_dv` `(B, H', W', C)` and `inside` `(B, H', W', 1)`.
    """
    corners, du, dv, inside = _neighbours(jnp.asarray(image), jnp.asarray(coords))
    i00, i10, i01, i11 = (vals * ok[..., None] for vals, ok in corners)
    du, dv = du[..., None], dv[..., None]
    sampled = i00 * (1 - du) * (1 - dv) + i10 * du * (1 - dv) + i01 * (1 - du) * dv + i11 * du * dv
    d_du = (i10 - i00) * (1 - dv) + (i11 - i01) * dv
    d_dv = (i01 - i00) * (1 - du) + (i11 - i10) * du
    return sampled, d_du, d_dv, inside


def area_downsample(x: ArrayLike, f: int) -> jax.Array:
    """`(..., H, W, C)` -> `(..., H / f, W / f, C)`: the mean of each `f x f` block (OpenCV's
    `INTER_AREA` for an integer factor; `H` and `W` divisible by `f`)."""
    x = jnp.asarray(x)
    if f == 1:
        return x
    *lead, h, w, c = x.shape
    return x.reshape(*lead, h // f, f, w // f, f, c).mean(axis=(-4, -2))
