"""Feature alignment (section 4.3): LayerNorm whose statistics are explicit, aligned state.

The algebra (Eqs. 4-7, the `"window"` and `"frame"` readings) is plain JAX in
`jaxvo.nets.statistics`; this module is its one Flax layer: `AlignedNorm` adds the per-channel
scale and shift and returns its statistics as a value, `(y, {name: LayerStats})`. No module
holds statistics between calls.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from jaxvo.nets.statistics import Alignment, LayerStats, normalise


class AlignedNorm(nnx.Module):
    """LayerNorm over `H x W x C` with per-channel scale and shift, and aligned statistics."""

    def __init__(self, features: int, name: str, *, eps: float = 1e-5):
        self.scale = nnx.Param(jnp.ones((features,)))
        self.bias = nnx.Param(jnp.zeros((features,)))
        self.name = name
        self.eps = eps

    def __call__(self, x: jax.Array, ctx: Alignment) -> tuple[jax.Array, dict[str, LayerStats]]:
        """Normalises `x` `(B, N, ..., C)` with `ctx.stats[name]`; returns `(y, {name: stats})`."""
        x_hat, stats = normalise(x, ctx.stats[self.name], ctx, self.eps)
        return x_hat * self.scale[...] + self.bias[...], {self.name: stats}
