"""Feature statistics (section 4.3) as plain JAX: the algebra of Eqs. 4-7, free of Flax.

Each normalisation layer has statistics `F = (mu, sigma^2)` over a feature map's values
(Eq. 4), and at iteration i (window `D_i`)

    F_hat_i = (mean, var) of D_i's feature maps                    (Eq. 4)
    F_i     = (1 - beta) F_{i-1} + beta F_hat_i,   F_0 = F_s        (Eqs. 5-6)
    f_hat   = (f - mu_i) / sqrt(sigma_i^2 + eps)                    (Eq. 7, before gamma, delta)

Two readings of "iteration", chosen by `unit`:
- `"window"` (the paper's, the default): `F_hat_i` is pooled over all `N x H x W x C` values of
  the window, one update per window, every frame of `D_i` normalised with `F_i`, and `F_i` is
  the state carried to the next window. `beta = 1` is LayerNorm over the window's tensor.
- `"frame"`: `F_hat_t` per frame and the recursion runs per frame inside the window, all frames
  at once with a small `(N, N)` weight matrix; the state carried on is `F_k` at `carry_index`
  k. `beta = 1` is per-frame LayerNorm.
Both keep `beta = 0` at the carried statistics (`F_s` at the start of a stream).

State is explicit: a forward pass reads an `Alignment` (the statistics `F_{i-1}` of every
layer, beta, the carry index and the unit) and every layer returns its `LayerStats` as a value.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

UNITS = ("window", "frame")


class FeatureStats(NamedTuple):
    """LayerNorm statistics: mean and variance, shape `()` (source) or `(B,)` (per stream)."""

    mean: jax.Array
    var: jax.Array


class Alignment(NamedTuple):
    """What the normalisation layers of one forward pass read (nothing is written to it).

    Attributes:
        stats: `{layer: F_{i-1}}`, `(B,)` leaves.
        beta: alignment rate in [0, 1] (1: plain LayerNorm); may be traced.
        carry_index: frame (pair) whose statistics and ConvLSTM state go to the next window.
        unit: `"window"` or `"frame"` (module docstring).
    """

    stats: dict[str, FeatureStats]
    beta: Any
    carry_index: int = 0
    unit: str = "window"


class LayerStats(NamedTuple):
    """A layer's statistics after a window: `carried` `F_i` `(B,)` for the next window, and
    `observed`, the batch mean of `F_hat` (scalars), from which training collects `F_s`."""

    carried: FeatureStats
    observed: FeatureStats


def frame_statistics(x: jax.Array) -> FeatureStats:
    """Per-frame statistics `(B, N)` of features `(B, N, ...)` over all trailing axes (Eq. 4)."""
    axes = tuple(range(2, x.ndim))
    mean = jnp.mean(x, axis=axes)
    var = jnp.mean(jnp.square(x - jnp.expand_dims(mean, axes)), axis=axes)
    return FeatureStats(mean, var)


def window_statistics(x: jax.Array) -> FeatureStats:
    """Statistics `(B,)` of features `(B, N, ...)` pooled over the window's frames (Eq. 4 on D_i)."""
    axes = tuple(range(1, x.ndim))
    mean = jnp.mean(x, axis=axes)
    var = jnp.mean(jnp.square(x - jnp.expand_dims(mean, axes)), axis=axes)
    return FeatureStats(mean, var)


def blend(prev: FeatureStats, observed: FeatureStats, beta) -> FeatureStats:
    """Eq. 6 once: `F_i = (1 - beta) F_{i-1} + beta F_hat_i` (any matching shapes)."""
    return FeatureStats(*((1.0 - beta) * p + beta * o for p, o in zip(prev, observed)))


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


def normalise(x: jax.Array, prev: FeatureStats, ctx: Alignment, eps: float) -> tuple[jax.Array, LayerStats]:
    """Eq. 7 without the affine part: `x` `(B, N, ..., C)` normalised with the aligned statistics.

    Args:
        x: features of one layer over the window.
        prev: this layer's `F_{i-1}`, `(B,)` each.
        ctx: beta, carry index and unit of the pass.
        eps: variance floor.

    Returns:
        `(x_hat, LayerStats)`.
    """
    expand = (slice(None),) + (None,) * (x.ndim - 1)
    if ctx.unit == "window":
        observed = window_statistics(x)  # (B,)
        stats = blend(prev, observed, ctx.beta)
        carried = stats
    else:
        observed = frame_statistics(x)  # (B, N)
        stats = align(prev, observed, ctx.beta)
        carried = FeatureStats(*(s[:, ctx.carry_index] for s in stats))
        expand = (slice(None), slice(None)) + (None,) * (x.ndim - 2)
    x_hat = (x - stats.mean[expand]) * jax.lax.rsqrt(stats.var[expand] + eps)
    return x_hat, LayerStats(carried, FeatureStats(*(jnp.mean(o) for o in observed)))


def check_unit(unit: str) -> str:
    if unit not in UNITS:
        raise ValueError(f"meta.align={unit!r}: expected 'window' or 'frame'")
    return unit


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
