"""MaskNet: per-pixel explainability mask from the warping residual (section 3.1).

Input of pair t: `[I_t, I_hat_t, |I_hat_t - I_t|]` (9 channels), where `I_hat_t` is `I_{t-1}`
warped into view t at full resolution. A U-Net (no ConvLSTM) outputs a sigmoid mask per scale.
"""

from __future__ import annotations

import jax
from flax import nnx

from jaxvo.config import ModelConfig
from jaxvo.nets.encoders import encoder_class
from jaxvo.nets.layers import Collected
from jaxvo.nets.remat import run_encoder
from jaxvo.nets.statistics import Alignment
from jaxvo.nets.unet import Decoder


class MaskNet(nnx.Module):
    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        kw = dict(eps=cfg.norm_eps, rngs=rngs)
        self.remat = cfg.remat
        self.encoder = encoder_class(cfg.encoder)(9, cfg.mask_channels, cfg.mask_kernels, "mask",
                               lstm_kernel=cfg.lstm_kernel, use_lstm=False, **kw)
        self.decoder = Decoder(cfg.mask_channels, "mask", num_scales=cfg.num_scales, out_channels=1, **kw)

    def __call__(self, x: jax.Array, ctx: Alignment) -> tuple[list[jax.Array], Collected]:
        """`(B, N-1, H, W, 9)` -> masks in (0, 1), finest first, `(B, N-1, H_s, W_s, 1)`, and statistics."""
        skips, _, enc_stats = run_encoder(self.encoder, x, ctx, None, self.remat)
        masks, dec_stats = self.decoder(skips, x.shape[2:4], ctx)
        return masks, enc_stats | dec_stats
