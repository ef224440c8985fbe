"""Edge-aware depth smoothness `L_r` (section 4.4)."""

from __future__ import annotations

import chex
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike


def edge_aware_smoothness(disp: ArrayLike, image: ArrayLike) -> jax.Array:
    """`mean |d_x D| exp(-|d_x I|) + |d_y D| exp(-|d_y I|)`.

    Applied to disparity normalised by its per-image mean (as Monodepth2 does) so that the
    term cannot be lowered by shrinking the monocular scale; image gradients are averaged over
    the colour channels.

    Args:
        disp: `(B, H, W, 1)` predicted disparity (inverse depth).
        image: `(B, H, W, 3)` image at the same resolution, in [0, 1].

    Returns:
        Scalar loss.
    """
    disp, image = jnp.asarray(disp), jnp.asarray(image)
    chex.assert_rank([disp, image], 4)
    chex.assert_equal_shape_prefix([disp, image], 3)
    d = disp / (jnp.mean(disp, axis=(1, 2, 3), keepdims=True) + 1e-7)
    dx = jnp.abs(d[:, :, 1:] - d[:, :, :-1])
    dy = jnp.abs(d[:, 1:] - d[:, :-1])
    ix = jnp.mean(jnp.abs(image[:, :, 1:] - image[:, :, :-1]), axis=-1, keepdims=True)
    iy = jnp.mean(jnp.abs(image[:, 1:] - image[:, :-1]), axis=-1, keepdims=True)
    return jnp.mean(dx * jnp.exp(-ix)) + jnp.mean(dy * jnp.exp(-iy))
