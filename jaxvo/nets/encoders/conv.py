"""The plain convolutional encoder of the paper's networks (SfMLearner's DispNet / PoseNet layout).

Each level is a stride-2 then a stride-1 `ConvNorm` (convolution, aligned LayerNorm, ReLU); the
ConvLSTM (section 4.2) runs over the window at the deepest level.
"""

from __future__ import annotations

from flax import nnx

from jaxvo.nets.conv_lstm import ConvLSTM, LSTMState
from jaxvo.nets.layers import ConvNorm, conv_out_size
from jaxvo.nets.statistics import Alignment


class Encoder(nnx.Module):
    """Levels of (stride-2 conv, stride-1 conv), each ConvNorm; optional ConvLSTM at the bottom."""

    def __init__(self, cin, channels, kernels, name, *, lstm_kernel, use_lstm, eps, rngs, lstm_unroll=False):
        layers = {}
        for i, (c, k) in enumerate(zip(channels, kernels)):
            layers[f"{i}a"] = ConvNorm(cin, c, k, 2, f"{name}.enc{i}a", eps=eps, rngs=rngs)
            layers[f"{i}b"] = ConvNorm(c, c, k, 1, f"{name}.enc{i}b", eps=eps, rngs=rngs)
            cin = c
        self.layers = nnx.Dict(layers)
        self.levels = len(channels)
        self.lstm = ConvLSTM(channels[-1], lstm_kernel, unroll=lstm_unroll, rngs=rngs) if use_lstm else None

    @staticmethod
    def feature_shapes(channels, height: int, width: int) -> list[tuple[int, int, int]]:
        """`(h, w, c)` of each level's features for `(height, width)` input, finest first."""
        return [(conv_out_size(height, i + 1), conv_out_size(width, i + 1), c) for i, c in enumerate(channels)]

    def __call__(self, x, ctx: Alignment, state: LSTMState | None):
        """`x` `(B, N, H, W, C)` -> per-level features (finest first), carried LSTM state, statistics."""
        skips, stats = [], {}
        for i in range(self.levels):
            for half in "ab":
                x, s = self.layers[f"{i}{half}"](x, ctx)
                stats |= s
            skips.append(x)
        if self.lstm is not None:
            skips[-1], state = self.lstm(skips[-1], state, ctx.carry_index)
        return skips, state, stats
