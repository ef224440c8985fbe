"""Feature alignment (section 4.3): LayerNorm whose statistics are explicit, aligned state.

Each normalisation layer has statistics `F = (mu, sigma^2)` over a feature map's values
(Eq. 4), and at iteration i (window `D_i`)

    F_hat_i = (mean, var) of D_i's feature maps                    (Eq. 4)
    F_i     = (1 - beta) F_{i-1} + beta F_hat_i,   F_0 = F_s        (Eqs. 5-6)
    f_hat   = gamma (f - mu_i) / sqrt(sigma_i^2 + eps) + delta      (Eq. 7)

Two readings of "iteration", chosen by `unit`:
- `"window"` (the paper's, the default): `F_hat_i` is pooled over all `N x H x W x C` values of
  the window, one update per window, every frame of `D_i` normalised with `F_i`, and `F_i` is
  the state carried to the next window. `beta = 1` is LayerNorm over the window's tensor.
- `"frame"`: `F_hat_t` per frame and the recursion runs per frame inside the window, all frames
  at once with a small `(N, N)` weight matrix; the state carried on is `F_k` at `carry_index`
  k. `beta = 1` is per-frame LayerNorm.
Both keep `beta = 0` at the carried statistics (`F_s` at the start of a stream).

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


class StatsTape:
    """Carries statistics into and out of the normalisation layers during one forward pass."""

    def __init__(self, stats: dict[str, FeatureStats], beta, carry_index: int, unit: str = "window"):
        if unit not in ("window", "frame"):
            raise ValueError(f"meta.align={unit!r}: expected 'window' or 'frame'")
        self.stats_in = stats
        self.beta = beta
        self.carry_index = carry_index
        self.unit = unit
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
        expand = (slice(None),) + (None,) * (x.ndim - 1)
        if tape.unit == "window":
            observed = window_statistics(x)  # (B,)
            stats = blend(tape.stats_in[self.name], observed, tape.beta)
            tape.stats_out[self.name] = stats
        else:
            observed = frame_statistics(x)  # (B, N)
            stats = align(tape.stats_in[self.name], observed, tape.beta)
            tape.stats_out[self.name] = FeatureStats(*(s[:, tape.carry_index] for s in stats))
            expand = (slice(None), slice(None)) + (None,) * (x.ndim - 2)
        tape.observed[self.name] = FeatureStats(*(jnp.mean(o) for o in observed))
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
