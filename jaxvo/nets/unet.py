"""The U-shaped decoder shared by DepthNet and MaskNet (SfMLearner's DispNet layout); the
encoders are `jaxvo.nets.encoders`."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from jaxvo.nets.layers import Collected, ConvHead, ConvNorm, upsample_to
from jaxvo.nets.statistics import Alignment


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

    def __call__(self, skips, size, ctx: Alignment) -> tuple[list[jax.Array], Collected]:
        """Per-level encoder features and the input `(H, W)` -> sigmoid maps, finest scale first,
        and the statistics of the decoder's layers."""
        sizes = [size] + [s.shape[2:4] for s in skips[:-1]]  # target (h, w) of decoder level j
        x, outs, stats = skips[-1], {}, {}
        for j in reversed(range(self.levels)):
            x, s = self.ups[str(j)](upsample_to(x, *sizes[j]), ctx)
            stats |= s
            if j > 0:
                x = jnp.concatenate([x, skips[j - 1]], axis=-1)
            x, s = self.iconvs[str(j)](x, ctx)
            stats |= s
            if j < self.num_scales:
                outs[j] = jax.nn.sigmoid(self.heads[str(j)](x))
        return [outs[s] for s in range(self.num_scales)], stats
