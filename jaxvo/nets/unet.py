"""The U-shaped encoder-decoder shared by DepthNet and MaskNet (SfMLearner's DispNet layout)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from jaxvo.nets.conv_lstm import ConvLSTM, LSTMState
from jaxvo.nets.feature_align import StatsTape
from jaxvo.nets.layers import ConvHead, ConvNorm, upsample_to


class Encoder(nnx.Module):
    """Levels of (stride-2 conv, stride-1 conv), each ConvNorm; optional ConvLSTM at the bottom."""

    def __init__(self, cin, channels, kernels, name, *, lstm_kernel, use_lstm, eps, rngs):
        layers = {}
        for i, (c, k) in enumerate(zip(channels, kernels)):
            layers[f"{i}a"] = ConvNorm(cin, c, k, 2, f"{name}.enc{i}a", eps=eps, rngs=rngs)
            layers[f"{i}b"] = ConvNorm(c, c, k, 1, f"{name}.enc{i}b", eps=eps, rngs=rngs)
            cin = c
        self.layers = nnx.Dict(layers)
        self.levels = len(channels)
        self.lstm = ConvLSTM(channels[-1], lstm_kernel, rngs=rngs) if use_lstm else None

    def __call__(self, x, tape: StatsTape, state: LSTMState | None):
        """`x` `(B, N, H, W, C)` -> per-level features (finest first), carried LSTM state."""
        skips = []
        for i in range(self.levels):
            x = self.layers[f"{i}b"](self.layers[f"{i}a"](x, tape), tape)
            skips.append(x)
        if self.lstm is not None:
            skips[-1], state = self.lstm(skips[-1], state, tape.carry_index)
        return skips, state


class Decoder(nnx.Module):
    """Upsample -> ConvNorm -> concat skip -> ConvNorm per level; sigmoid heads at the finest scales."""

    def __init__(self, channels, name, *, num_scales, out_channels, eps, rngs):
        levels = len(channels)
        dec = [max(channels[0] // 2, 4)] + list(channels[:-1])  # output channels per level
        ups, iconvs, heads = {}, {}, {}
        cin = channels[-1]
        for j in reversed(range(levels)):
            ups[str(j)] = ConvNorm(cin, dec[j], 3, 1, f"{name}.up{j}", eps=eps, rngs=rngs)
            skip = channels[j - 1] if j > 0 else 0
            iconvs[str(j)] = ConvNorm(dec[j] + skip, dec[j], 3, 1, f"{name}.iconv{j}", eps=eps, rngs=rngs)
            if j < num_scales:
                heads[str(j)] = ConvHead(dec[j], out_channels, rngs=rngs)
            cin = dec[j]
        self.ups, self.iconvs, self.heads = nnx.Dict(ups), nnx.Dict(iconvs), nnx.Dict(heads)
        self.levels, self.num_scales = levels, num_scales

    def __call__(self, skips, size, tape: StatsTape) -> list[jax.Array]:
        """Per-level encoder features and the input `(H, W)` -> sigmoid maps, finest scale first."""
        sizes = [size] + [s.shape[2:4] for s in skips[:-1]]  # target (h, w) of decoder level j
        x, outs = skips[-1], {}
        for j in reversed(range(self.levels)):
            x = self.ups[str(j)](upsample_to(x, *sizes[j]), tape)
            if j > 0:
                x = jnp.concatenate([x, skips[j - 1]], axis=-1)
            x = self.iconvs[str(j)](x, tape)
            if j < self.num_scales:
                outs[j] = jax.nn.sigmoid(self.heads[str(j)](x))
        return [outs[s] for s in range(self.num_scales)]
