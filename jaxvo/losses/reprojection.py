"""Peers' photometric switches for small self-supervised VO (issue 12), off in every paper preset.

- monodepth2's **per-pixel minimum reprojection** (`loss.min_reprojection`): each target frame
  is reconstructed from both neighbours, `t - 1` and `t + 1`, and each pixel takes the smaller
  photometric error, so a pixel occluded in one neighbour is explained by the other.
- monodepth2's **auto-masking** (`loss.automask`): a pixel whose error against the *unwarped*
  neighbour is already lower than against the warped one (a static camera, an object moving
  with the camera, a textureless region) is left out of the mean. monodepth2 writes it as the
  minimum over the warped and the identity errors; as a mask the identity-won pixels drop out of
  the mean instead of adding a constant, which has the same gradient up to the normaliser.

The photometric error is the per-pixel form of section 4.4's appearance term,
`pe = (1 - alpha_s) |I_hat - I|_1 + alpha_s (1 - SSIM) / 2` (L1 over channels as `loss.l1`).
"""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from jaxvo.losses.photometric import masked_mean, pixel_terms

_LARGE = 1e4  # error of a candidate that is out of view (any real error is below 2)


def photometric_error(target: ArrayLike, image: ArrayLike, *, alpha_s: float = 0.85, window: int = 5,
                      l1: str = "sum") -> jax.Array:
    """Per-pixel `pe(I_hat, I)`, `(B, H, W, 1)`, of `(B, H, W, 3)` images in [0, 1]."""
    target, image = jnp.asarray(target), jnp.asarray(image)
    chex.assert_rank([target, image], 4)
    err_l1, dssim = pixel_terms(target, image, window=window, l1=l1)
    return (1.0 - alpha_s) * err_l1 + alpha_s * dssim


def auto_mask(target: ArrayLike, warped: ArrayLike, source: ArrayLike, **pe_kw) -> jax.Array:
    """monodepth2's auto-mask `(B, H, W, 1)`: 1 where `pe(warped) < pe(source)` (no gradient)."""
    keep = photometric_error(target, warped, **pe_kw) < photometric_error(target, source, **pe_kw)
    return jax.lax.stop_gradient(keep.astype(jnp.float32))


def min_reprojection_loss(target: ArrayLike, warped: ArrayLike, valid: ArrayLike, source: ArrayLike | None = None,
                          *, alpha_s: float = 0.85, window: int = 5, l1: str = "sum") -> jax.Array:
    """Per-pixel minimum of the photometric error over K reconstructions of each target.

    Args:
        target: `(B, H, W, 3)` target images.
        warped: `(B, K, H, W, 3)` the target reconstructed from K source frames.
        valid: `(B, K, H, W, 1)` 1 where reconstruction k is in view (a missing neighbour: all 0).
        source: `(B, K, H, W, 3)` the K source frames unwarped: with them, auto-masking (a pixel
            counts only where the best warped error is below the best identity error).
        alpha_s, window, l1: the appearance term's settings.

    Returns:
        Scalar: the mean over pixels with at least one in-view reconstruction (and, with
        `source`, not auto-masked) of the per-pixel minimum error.
    """
    target, warped, valid = jnp.asarray(target), jnp.asarray(warped), jnp.asarray(valid)
    chex.assert_rank([target, warped, valid], [4, 5, 5])
    k = warped.shape[1]
    kw = dict(alpha_s=alpha_s, window=window, l1=l1)

    def per_candidate(images):  # (B, K, H, W, 3) -> (B, K, H, W, 1)
        flat = images.reshape((-1,) + images.shape[2:])
        errs = photometric_error(jnp.repeat(target, k, axis=0), flat, **kw)
        return errs.reshape(images.shape[:-1] + (1,))

    err = jnp.where(valid > 0, per_candidate(warped), _LARGE)
    best = jnp.min(err, axis=1)  # (B, H, W, 1)
    weight = (jnp.max(valid, axis=1) > 0).astype(jnp.float32)
    if source is not None:
        present = jnp.max(valid, axis=(2, 3, 4), keepdims=True) > 0  # (B, K, 1, 1, 1): neighbour k exists
        identity = jnp.min(jnp.where(present, per_candidate(jnp.asarray(source)), _LARGE), axis=1)
        weight = weight * jax.lax.stop_gradient((best < identity).astype(jnp.float32))
    return masked_mean(best, weight)
