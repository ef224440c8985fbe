"""Differentiable bilinear sampling of images at real-valued pixel coordinates."""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike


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
    image, coords = jnp.asarray(image), jnp.asarray(coords)
    chex.assert_rank([image, coords], 4)
    b, h, w, c = image.shape
    u, v = coords[..., 0], coords[..., 1]
    u0, v0 = jnp.floor(u), jnp.floor(v)
    du, dv = u - u0, v - v0
    flat = image.reshape(b, h * w, c)

    def corner(ui, vi, weight):
        ok = (ui >= 0) & (ui <= w - 1) & (vi >= 0) & (vi <= h - 1)
        idx = (jnp.clip(vi, 0, h - 1) * w + jnp.clip(ui, 0, w - 1)).astype(jnp.int32)
        vals = jnp.take_along_axis(flat, idx.reshape(b, -1, 1), axis=1).reshape(*idx.shape, c)
        return vals * (weight * ok)[..., None]

    sampled = (
        corner(u0, v0, (1 - du) * (1 - dv))
        + corner(u0 + 1, v0, du * (1 - dv))
        + corner(u0, v0 + 1, (1 - du) * dv)
        + corner(u0 + 1, v0 + 1, du * dv)
    )
    # A tolerance of 1e-3 px keeps border pixels valid under float round-off (identity warps).
    tol = 1e-3
    inside = (u >= -tol) & (u <= w - 1 + tol) & (v >= -tol) & (v <= h - 1 + tol)
    return sampled, inside[..., None]


def bilinear_sample_with_gradient(image: ArrayLike, coords: ArrayLike) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """`bilinear_sample` and its derivatives in `u` and `v`, in closed form.

    The derivative of the bilinear interpolant (zero padding included) is what autodiff gives
    for `bilinear_sample` (the floor has zero derivative): for `d/du`, the differences of the
    right and left neighbours weighted by `1 - dv` and `dv`; likewise for `d/dv`.

    Returns:
        `sampled`, `d_du`, `d_dv` `(B, H', W', C)` and `inside` `(B, H', W', 1)`.
    """
    image, coords = jnp.asarray(image), jnp.asarray(coords)
    chex.assert_rank([image, coords], 4)
    b, h, w, c = image.shape
    u, v = coords[..., 0], coords[..., 1]
    u0, v0 = jnp.floor(u), jnp.floor(v)
    du, dv = (u - u0)[..., None], (v - v0)[..., None]
    flat = image.reshape(b, h * w, c)

    def corner(ui, vi):
        ok = (ui >= 0) & (ui <= w - 1) & (vi >= 0) & (vi <= h - 1)
        idx = (jnp.clip(vi, 0, h - 1) * w + jnp.clip(ui, 0, w - 1)).astype(jnp.int32)
        vals = jnp.take_along_axis(flat, idx.reshape(b, -1, 1), axis=1).reshape(*idx.shape, c)
        return vals * ok[..., None]

    i00, i10, i01, i11 = corner(u0, v0), corner(u0 + 1, v0), corner(u0, v0 + 1), corner(u0 + 1, v0 + 1)
    sampled = i00 * (1 - du) * (1 - dv) + i10 * du * (1 - dv) + i01 * (1 - du) * dv + i11 * du * dv
    d_du = (i10 - i00) * (1 - dv) + (i11 - i01) * dv
    d_dv = (i01 - i00) * (1 - du) + (i11 - i10) * du
    tol = 1e-3
    inside = (u >= -tol) & (u <= w - 1 + tol) & (v >= -tol) & (v <= h - 1 + tol)
    return sampled, d_du, d_dv, inside[..., None]


def area_downsample(x: ArrayLike, f: int) -> jax.Array:
    """`(..., H, W, C)` -> `(..., H / f, W / f, C)`: the mean of each `f x f` block (OpenCV's
    `INTER_AREA` for an integer factor; `H` and `W` divisible by `f`)."""
    x = jnp.asarray(x)
    if f == 1:
        return x
    *lead, h, w, c = x.shape
    return x.reshape(*lead, h // f, f, w // f, f, c).mean(axis=(-4, -2))
