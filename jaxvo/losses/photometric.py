"""Appearance terms (section 4.4): SSIM, masked L1, their mix, and the mask regulariser."""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

_C1, _C2 = 0.01**2, 0.03**2  # SSIM constants for images in [0, 1]
_EPS = 1e-7


def _box_filter(x: jax.Array, size: int) -> jax.Array:
    """Mean over `size x size` windows of `(B, H, W, C)` with reflect padding (same size out)."""
    r = size // 2
    x = jnp.pad(x, ((0, 0), (r, r), (r, r), (0, 0)), mode="reflect")
    summed = jax.lax.reduce_window(x, 0.0, jax.lax.add, (1, size, size, 1), (1, 1, 1, 1), "VALID")
    return summed / (size * size)


def ssim(x: ArrayLike, y: ArrayLike, *, window: int = 5) -> jax.Array:
    """Per-pixel structural similarity of two images.

    Args:
        x: `(B, H, W, C)` image in [0, 1].
        y: `(B, H, W, C)` image in [0, 1].
        window: side of the uniform window (px; paper: 5).

    Returns:
        `(B, H, W, C)` SSIM map in [-1, 1], reflect-padded at the borders.
    """
    x, y = jnp.asarray(x), jnp.asarray(y)
    chex.assert_rank([x, y], 4)
    chex.assert_equal_shape([x, y])
    mu_x, mu_y = _box_filter(x, window), _box_filter(y, window)
    var_x = _box_filter(x * x, window) - mu_x**2
    var_y = _box_filter(y * y, window) - mu_y**2
    cov = _box_filter(x * y, window) - mu_x * mu_y
    num = (2 * mu_x * mu_y + _C1) * (2 * cov + _C2)
    den = (mu_x**2 + mu_y**2 + _C1) * (var_x + var_y + _C2)
    return num / den


def masked_mean(values: jax.Array, weights: jax.Array) -> jax.Array:
    """`sum(w * v) / sum(w)` with a guarded denominator (out-of-view pixels have w = 0)."""
    return jnp.sum(values * weights) / (jnp.sum(weights) + _EPS)


def pixel_terms(target: jax.Array, image: jax.Array, *, window: int = 5, l1: str = "sum") -> tuple[jax.Array, jax.Array]:
    """Per-pixel `|I_hat - I|_1` (channels summed or averaged as `l1`) and `(1 - SSIM) / 2`
    (clipped to [0, 1], averaged over channels), each `(B, H, W, 1)`."""
    reduce = jnp.sum if l1 == "sum" else jnp.mean
    err_l1 = reduce(jnp.abs(image - target), axis=-1, keepdims=True)
    dssim = jnp.mean(jnp.clip((1.0 - ssim(image, target, window=window)) / 2.0, 0.0, 1.0), axis=-1, keepdims=True)
    return err_l1, dssim


def appearance_loss(
    target: ArrayLike,
    warped: ArrayLike,
    valid: ArrayLike,
    mask: ArrayLike | None = None,
    *,
    alpha_s: float = 0.85,
    lambda_m: float = 0.01,
    window: int = 5,
    l1: str = "sum",
) -> jax.Array:
    """Appearance loss `L_a` (section 4.4).

    `L_a = lambda_m L_m(M) + (1 - alpha_s) mean(M |I_hat - I|_1) + alpha_s mean((1 - SSIM) / 2)`,
    means over the valid (in-view) pixels; `L_m = mean(-log M)` is SfMLearner's cross-entropy of
    the mask towards 1, which keeps the mask from the trivial all-zero solution.

    Args:
        target: `(B, H, W, 3)` target image `I`.
        warped: `(B, H, W, 3)` synthesised view `I_hat`.
        valid: `(B, H, W, 1)` 1 where `I_hat` is defined.
        mask: `(B, H, W, 1)` explainability mask in (0, 1), or None for no mask.
        alpha_s: SSIM weight (paper: 0.85).
        lambda_m: mask regulariser weight (paper: 0.01).
        window: SSIM window (paper: 5).
        l1: `"sum"` over colour channels (the paper's `||I_hat - I||_1`) or `"mean"`
            (SfMLearner's code); SSIM is averaged over channels either way.

    Returns:
        Scalar loss.
    """
    target, warped, valid = jnp.asarray(target), jnp.asarray(warped), jnp.asarray(valid)
    chex.assert_rank([target, warped, valid], 4)
    if l1 not in ("sum", "mean"):
        raise ValueError(f"loss.l1={l1!r}: expected 'sum' or 'mean'")
    l1, dssim = pixel_terms(target, warped, window=window, l1=l1)
    weighted_l1 = l1 if mask is None else mask * l1
    loss = (1.0 - alpha_s) * masked_mean(weighted_l1, valid) + alpha_s * masked_mean(dssim, valid)
    if mask is not None:
        loss = loss + lambda_m * mask_regulariser(mask)
    return loss


def mask_regulariser(mask: ArrayLike) -> jax.Array:
    """`L_m`: binary cross-entropy of the mask against the label 1, `mean(-log M)`."""
    return -jnp.mean(jnp.log(jnp.clip(jnp.asarray(mask), _EPS, 1.0)))
