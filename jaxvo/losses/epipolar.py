"""Epipolar loss: the Sampson distance of tracked correspondences under the predicted pose.

A peer's switch for small self-supervised VO, not the paper's (`loss.lambda_e`, 0 in every
preset): SfMLearner++ (Prasad & Bhowmick, 2018) and Zhao et al. (CVPR 2020) add
two-view epipolar geometry of classical matches to the photometric loss. It needs no labels and
no depth; it constrains the rotation and the direction of translation directly, which the
photometric loss teaches a small PoseNet slowly (issue 12: after thousands of steps the
PoseNet still predicts a constant heading).

For `T_prev_cur = [R | t]` (`X_prev = R X_cur + t`) the essential matrix is
`E = [t_hat]_x R` with `t_hat = t / |t|`, and matches `(x_prev, x_cur)` in normalised camera
coordinates (`K^-1 [u, v, 1]`) satisfy `x_prev^T E x_cur = 0`. The Sampson distance

    d^2 = (x_prev^T E x_cur)^2 / ((E x_cur)_1^2 + (E x_cur)_2^2 + (E^T x_prev)_1^2 + (E^T x_prev)_2^2)

is the first-order geometric error, in units of the focal length (about radians), so the
weight does not depend on the resolution. The loss is the weighted mean of `sqrt(d^2 + eps^2)`
(a smooth L1, robust to the inliers' residual noise).
"""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp

from jaxvo.geometry.camera import inverse_intrinsics


def skew(v: jax.Array) -> jax.Array:
    """`(..., 3)` -> `(..., 3, 3)` cross-product matrices `[v]_x`."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = jnp.zeros_like(x)
    return jnp.stack([jnp.stack([o, -z, y], -1), jnp.stack([z, o, -x], -1), jnp.stack([-y, x, o], -1)], -2)


def essential(T_prev_cur: jax.Array, eps: float = 1e-12) -> jax.Array:
    """`(..., 4, 4)` poses -> `(..., 3, 3)` essential matrices `[t / |t|]_x R`."""
    R, t = T_prev_cur[..., :3, :3], T_prev_cur[..., :3, 3]
    t_hat = t / jnp.sqrt(jnp.sum(jnp.square(t), -1, keepdims=True) + eps)
    return skew(t_hat) @ R


def sampson_sq(E: jax.Array, x_prev: jax.Array, x_cur: jax.Array) -> jax.Array:
    """Squared Sampson distances `(P, M)` of homogeneous normalised points `(P, M, 3)` under `E` `(P, 3, 3)`."""
    Ex = jnp.einsum("pij,pmj->pmi", E, x_cur)
    Etx = jnp.einsum("pji,pmj->pmi", E, x_prev)
    num = jnp.square(jnp.sum(x_prev * Ex, -1))
    den = jnp.sum(jnp.square(Ex[..., :2]), -1) + jnp.sum(jnp.square(Etx[..., :2]), -1)
    return num / (den + 1e-12)


def epipolar_loss(T_prev_cur: jax.Array, matches: jax.Array, weight: jax.Array, K: jax.Array,
                  eps: float = 1e-3) -> jax.Array:
    """Weighted mean robust Sampson distance of the matches of every pair.

    Args:
        T_prev_cur: `(P, 4, 4)` predicted poses of P pairs.
        matches: `(P, M, 4)` rows `(u_prev, v_prev, u_cur, v_cur)` in px.
        weight: `(P, M)` match weights (0 for padding).
        K: `(P, 3, 3)` intrinsics (px) of the matches' resolution.
        eps: smoothing of `sqrt(d^2 + eps^2)` (focal-length units).

    Returns:
        scalar loss (0 when every weight is 0).
    """
    chex.assert_rank([T_prev_cur, matches, weight, K], [3, 3, 2, 3])
    Kinv = inverse_intrinsics(K)

    def normalised(uv):
        h = jnp.concatenate([uv, jnp.ones_like(uv[..., :1])], -1)
        return jnp.einsum("pij,pmj->pmi", Kinv, h)

    d2 = sampson_sq(essential(T_prev_cur), normalised(matches[..., :2]), normalised(matches[..., 2:]))
    d = jnp.sqrt(d2 + eps**2) - eps
    return jnp.sum(weight * d) / jnp.maximum(jnp.sum(weight), 1.0)
