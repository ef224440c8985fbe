"""SC-SfMLearner's geometry-consistency term (Bian et al., NeurIPS 2019), `loss.lambda_gc`.

Each target pixel's 3-D point, `X = T_src_tgt D_t(p) K^-1 p`, has a depth `z(X)` in the source
camera (the *computed* depth) and lands at `p' ~ K X`, where the source's own predicted depth
`D_s(p')` (the *interpolated* depth) should agree with it. The normalised difference

    D_diff(p) = |z(X) - D_s(p')| / (z(X) + D_s(p'))          in [0, 1)

is averaged over the pixels that project inside the source view and in front of it. It ties the
two frames' depths to one scale through the predicted pose, so the scale of the translation is
consistent from pair to pair (SC-SfMLearner's "scale-consistent" VO). Being a ratio it does not
depend on the common scale of depth and translation, and the self-supervised depth's arbitrary
scale is free. SC-SfMLearner weighs it 0.5; its self-discovered mask `1 - D_diff` (weights on
the photometric term) is not part of this switch.
"""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from jaxvo.geometry import camera, sampling
from jaxvo.geometry.warp import DEPTH_CLAMP, source_points
from jaxvo.losses.photometric import masked_mean


def depth_difference(tgt_depth: ArrayLike, src_depth: ArrayLike, T_src_tgt: ArrayLike,
                     K: ArrayLike) -> tuple[jax.Array, jax.Array]:
    """Per-pixel `D_diff` of the target's points against the source's depth map.

    Args:
        tgt_depth: `(B, H, W, 1)` z-depth of the target view.
        src_depth: `(B, H, W, 1)` z-depth of the source view (same units).
        T_src_tgt: `(B, 4, 4)` target-to-source transform.
        K: `(B, 3, 3)` intrinsics shared by both views (px).

    Returns:
        `diff` `(B, H, W, 1)` in [0, 1) and `valid` `(B, H, W, 1)` float in {0, 1}: 1 where the
        point projects inside the source image and in front of its camera.
    """
    tgt_depth, src_depth = jnp.asarray(tgt_depth), jnp.asarray(src_depth)
    chex.assert_rank([tgt_depth, src_depth, T_src_tgt, K], [4, 4, 3, 3])
    chex.assert_equal_shape([tgt_depth, src_depth])
    points_src = source_points(tgt_depth, T_src_tgt, K)  # the warp's own back-projection
    coords, in_front = camera.project(points_src, K)
    computed = jnp.maximum(points_src[..., 2:3], DEPTH_CLAMP)
    interpolated, inside = sampling.bilinear_sample(jnp.maximum(src_depth, DEPTH_CLAMP), coords)
    valid = (inside & in_front).astype(tgt_depth.dtype)
    # Out of view the sample is 0: keep the quotient finite there (its weight is 0).
    interpolated = jnp.where(valid > 0, interpolated, computed)
    diff = jnp.abs(computed - interpolated) / (computed + interpolated)
    return diff, valid


def depth_consistency_loss(tgt_depth: ArrayLike, src_depth: ArrayLike, T_src_tgt: ArrayLike,
                           K: ArrayLike) -> jax.Array:
    """`L_GC`: the mean of `D_diff` over the pixels in view of the source (a scalar)."""
    diff, valid = depth_difference(tgt_depth, src_depth, T_src_tgt, K)
    return masked_mean(diff, valid)
