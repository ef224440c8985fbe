"""A pull of the network's pose toward a prior pose of the same pair, `loss.lambda_p`.

Online adaptation's feedback of the refined poses (`adapt.refine_distill`; not the paper's): the
direct refinement (jaxvo/geometry/refine.py) finds each pair's pose to a fraction of a pixel, but
only after the network's forward, and the network itself never learns it. This term teaches it:
per pair, the smooth-L1 (Huber, threshold 1) of the pose-vector difference, in units that make
a rotation and a translation error comparable,

    d_rot = (r_net - r_prior) / 0.01            (per 0.01 rad, 0.57 deg)
    d_t   = (t_net - t_prior) / (0.01 |t_prior|)  (per 1 % of the prior's length)

averaged over the six components and over the pairs whose prior is known. The translation is
relative, so the term does not depend on the arbitrary scale of a self-supervised depth (the
refinement keeps the network's scale). The prior is a constant (no gradient flows into it).
"""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from jaxvo.geometry import matrix_to_pose_vec

ROT_UNIT = 0.01  # rad: a rotation difference of this size weighs as a 1 % translation difference
T_UNIT = 0.01  # the translation difference's unit, a fraction of the prior's length


def smooth_l1(x: jax.Array) -> jax.Array:
    """Huber with threshold 1: `x^2 / 2` for `|x| < 1`, else `|x| - 1/2`."""
    a = jnp.abs(x)
    return jnp.where(a < 1.0, 0.5 * a**2, a - 0.5)


def pose_prior_loss(pose: ArrayLike, prior: ArrayLike, known: ArrayLike) -> jax.Array:
    """The mean smooth-L1 distance of the network's poses to their priors over the known pairs.

    Args:
        pose: `(P, 6)` the network's pose vectors `(rx, ry, rz, tx, ty, tz)` (rad, depth units).
        prior: `(P, 4, 4)` the prior transforms of the same pairs (`T_src_tgt`, as `pose`).
        known: `(P,)` 1 where the prior is known, 0 where not.

    Returns:
        scalar; 0 where no pair is known.
    """
    pose, prior, known = jnp.asarray(pose), jnp.asarray(prior), jnp.asarray(known, jnp.float32)
    chex.assert_rank([pose, prior, known], [2, 3, 1])
    q = jax.lax.stop_gradient(matrix_to_pose_vec(prior))
    length = jnp.linalg.norm(q[:, 3:], axis=-1, keepdims=True)
    d = jnp.concatenate([(pose[:, :3] - q[:, :3]) / ROT_UNIT,
                         (pose[:, 3:] - q[:, 3:]) / (T_UNIT * jnp.maximum(length, 1e-6))], axis=-1)
    per_pair = jnp.mean(smooth_l1(d), axis=-1)
    return jnp.sum(known * per_pair) / jnp.maximum(jnp.sum(known), 1.0)
