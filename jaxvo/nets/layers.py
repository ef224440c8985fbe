"""Building blocks: convolution + aligned LayerNorm + ReLU, heads, and nearest upsampling.

Every feature tensor is `(B, N, H, W, C)`: a batch of windows of N frames (or N - 1 pairs).
Convolutions fold `B x N` into one batch, so the window's frames go through the convolutional
layers together; only the ConvLSTM (conv_lstm.py) runs sequentially over N.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from jaxvo.nets.feature_align import AlignedNorm
from jaxvo.nets.statistics import Alignment, LayerStats

Collected = dict[str, LayerStats]  # the statistics a block returns, by layer name


def fold(x: jax.Array) -> jax.Array:
    """`(B, N, ...)` -> `(B * N, ...)`."""
    return x.reshape((-1,) + x.shape[2:])


def unfold(x: jax.Array, n: int) -> jax.Array:
    """`(B * N, ...)` -> `(B, N, ...)`."""
    return x.reshape((-1, n) + x.shape[1:])


class ConvNorm(nnx.Module):
    """Conv -> aligned LayerNorm -> ReLU (section 5.1: LN and ReLU in every non-output layer)."""

    def __init__(self, cin: int, cout: int, kernel: int, stride: int, name: str, *, eps: float, rngs: nnx.Rngs):
        self.conv = nnx.Conv(cin, cout, (kernel, kernel), (stride, stride), padding="SAME", rngs=rngs)
        self.norm = AlignedNorm(cout, name, eps=eps)

    def __call__(self, x: jax.Array, ctx: Alignment) -> tuple[jax.Array, Collected]:
        y, stats = self.norm(unfold(self.conv(fold(x)), x.shape[1]), ctx)
        return jax.nn.relu(y), stats


class DenseNorm(nnx.Module):
    """Fully connected -> aligned LayerNorm -> ReLU, on `(B, N, C)` features."""

    def __init__(self, cin: int, cout: int, name: str, *, eps: float, rngs: nnx.Rngs):
        self.dense = nnx.Linear(cin, cout, rngs=rngs)
        self.norm = AlignedNorm(cout, name, eps=eps)

    def __call__(self, x: jax.Array, ctx: Alignment) -> tuple[jax.Array, Collected]:
        y, stats = self.norm(self.dense(x), ctx)
        return jax.nn.relu(y), stats


class ConvHead(nnx.Module):
    """Output convolution (no normalisation, no activation: the caller applies it)."""

    def __init__(self, cin: int, cout: int, *, rngs: nnx.Rngs):
        self.conv = nnx.Conv(cin, cout, (3, 3), padding="SAME", rngs=rngs)

    def __call__(self, x: jax.Array) -> jax.Array:
        return unfold(self.conv(fold(x)), x.shape[1])


def upsample_to(x: jax.Array, height: int, width: int) -> jax.Array:
    """Nearest 2x upsampling of `(B, N, h, w, C)`, cropped to `(height, width)`.

    Repeat + crop instead of a transposed convolution or a general resize: its backward is a
    cheap reshape-sum on every backend (transposed convolutions are slow to differentiate on
    XLA:CPU).
    """
    y = jnp.repeat(jnp.repeat(x, 2, axis=2), 2, axis=3)
    return y[:, :, :height, :width]


def conv_out_size(size: int, levels: int) -> int:
    """Spatial size after `levels` stride-2 'SAME' convolutions (ceil division each time)."""
    for _ in range(levels):
        size = -(-size // 2)
    return size
