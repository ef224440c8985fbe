"""Feature alignment (section 4.3): LayerNorm whose statistics are explicit, aligned state.

Each normalisation layer has statistics `F = (mu, sigma^2)` over a feature map's `H x W x C`
values (Eq. 4). In a window the layer sees frames `t = 0 .. N-1` in stream order, and

    F_hat_t = (mean, var) of frame t's feature map              (Eq. 4, per frame)
    F_t     = (1 - beta) F_{t-1} + beta F_hat_t,   F_{-1} = carried state   (Eq. 6)
    f_hat   = gamma (f - mu_t) / sqrt(sigma_t^2 + eps) + delta               (Eq. 7)

Choice: `F_hat` is computed per frame (not per window), so `beta = 1` is exactly plain
LayerNorm and `beta = 0` keeps the carried statistics (`F_s` at adaptation start, Eq. 5).
The recursion over a window is linear, so all frames are normalised at once with a small
`(N, N)` weight matrix instead of a sequential loop. Between windows the state carried on is
`F_k` at `carry_index` k: the statistics after the last frame that leaves the window.

Statistics flow through one forward pass on a `StatsTape`, created and consumed inside
`nets.model.apply`; no module holds statistics between calls.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from flax import nnx


class FeatureStats(NamedTuple):
    """LayerNorm statistics: mean and variance, shape `()` (source) or `(B,)` (per stream)."""

    mean: jax.Array
    var: jax.Array


def frame_statistics(x: jax.Array) -> FeatureStats:
    """Per-frame statistics `(B, N)` of features `(B, N, ...)` over all trailing axes (Eq. 4)."""
    axes = tuple(range(2, x.ndim))
    mean = jnp.mean(x, axis=axes)
    var = jnp.mean(jnp.square(x - jnp.expand_dims(mean, axes)), axis=axes)
    return FeatureStats(mean, var)


def align(prev: FeatureStats, observed: FeatureStats, beta) -> FeatureStats:
    """Runs Eq. 6 over a window: `F_t = (1 - beta) F_{t-1} + beta F_hat_t`.

    Args:
        prev: statistics before the window, `(B,)` each.
        observed: per-frame statistics `F_hat`, `(B, N)` each.
        beta: alignment rate in [0, 1] (paper: 0.5); may be traced.

    Returns:
        `F_t` for every frame, `(B, N)` each.
    """
    n = observed.mean.shape[1]
    t = jnp.arange(n)
    decay = 1.0 - beta
    # F_t = decay^(t+1) F_{-1} + sum_{j<=t} beta decay^(t-j) F_hat_j; exponents are clipped
    # at zero before the power so beta = 1 (decay = 0) yields 0^0 = 1 only on the diagonal.
    lag = t[:, None] - t[None, :]
    weights = jnp.where(lag >= 0, beta * decay ** jnp.maximum(lag, 0), 0.0)  # (N, N)
    carry_w = decay ** (t + 1)  # (N,)

    def run(p, o):
        return carry_w[None, :] * p[:, None] + jnp.einsum("tj,bj->bt", weights, o)

    return FeatureStats(run(prev.mean, observed.mean), run(prev.var, observed.var))


class StatsTape:
    """Carries statistics into and out of the normalisation layers during one forward pass."""

    def __init__(self, stats: dict[str, FeatureStats], beta, carry_index: int):
        self.stats_in = stats
        self.beta = beta
        self.carry_index = carry_index
        self.stats_out: dict[str, FeatureStats] = {}
        self.observed: dict[str, FeatureStats] = {}


class AlignedNorm(nnx.Module):
    """LayerNorm over `H x W x C` with per-channel scale and shift, and aligned statistics."""

    def __init__(self, features: int, name: str, *, eps: float = 1e-5):
        self.scale = nnx.Param(jnp.ones((features,)))
        self.bias = nnx.Param(jnp.zeros((features,)))
        self.name = name
        self.eps = eps

    def __call__(self, x: jax.Array, tape: StatsTape) -> jax.Array:
        """Normalises `x` `(B, N, ..., C)`; reads and writes this layer's entry on `tape`."""
        observed = frame_statistics(x)
        stats = align(tape.stats_in[self.name], observed, tape.beta)
        tape.stats_out[self.name] = FeatureStats(*(s[:, tape.carry_index] for s in stats))
        tape.observed[self.name] = FeatureStats(*(jnp.mean(o) for o in observed))
        expand = (slice(None), slice(None)) + (None,) * (x.ndim - 2)
        x_hat = (x - stats.mean[expand]) * jax.lax.rsqrt(stats.var[expand] + self.eps)
        return x_hat * self.scale[...] + self.bias[...]


def default_stats(names) -> dict[str, FeatureStats]:
    """Source statistics before any training: zero mean, unit variance, for each layer name."""
    return {n: FeatureStats(jnp.zeros(()), jnp.ones(())) for n in names}


def stream_stats(source: dict[str, FeatureStats], batch: int) -> dict[str, FeatureStats]:
    """Per-stream state `F_0 = F_s` (Eq. 5), broadcast to `(B,)` for a batch of streams."""
    return {k: FeatureStats(*(jnp.broadcast_to(s, (batch,)) for s in v)) for k, v in source.items()}


def update_source(source, observed, momentum: float):
    """EMA of the observed statistics during training: the collected source statistics `F_s`.

    Layers absent from `observed` (MaskNet when the mask is off) keep their statistics.
    """
    def ema(k):
        if k not in observed:
            return source[k]
        return FeatureStats(*(momentum * s + (1 - momentum) * o for s, o in zip(source[k], observed[k])))

    return {k: ema(k) for k in source}
