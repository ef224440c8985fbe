"""DepthNet: U-shaped disparity network with a ConvLSTM in its encoder (sections 3.1, 4.2)."""

from __future__ import annotations

import jax
from flax import nnx

from jaxvo.config import ModelConfig
from jaxvo.nets.conv_lstm import LSTMState
from jaxvo.nets.encoders import encoder_class
from jaxvo.nets.remat import run_encoder
from jaxvo.nets.statistics import Alignment
from jaxvo.nets.unet import Decoder

IMAGE_MEAN, IMAGE_STD = 0.45, 0.225  # input standardisation of [0, 1] images


class DepthNet(nnx.Module):
    """`(B, N, H, W, 3)` frames -> multi-scale disparity and depth of every frame."""

    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        kw = dict(eps=cfg.norm_eps, rngs=rngs)
        self.remat = cfg.remat
        self.encoder = encoder_class(cfg.encoder)(3, cfg.depth_channels, cfg.depth_kernels, "depth",
                               lstm_kernel=cfg.lstm_kernel, use_lstm=cfg.conv_lstm,
                               lstm_unroll=cfg.lstm_unroll, **kw)
        self.decoder = Decoder(cfg.depth_channels, "depth", num_scales=cfg.num_scales, out_channels=1, **kw)
        self.disp_min, self.disp_max = 1.0 / cfg.max_depth, 1.0 / cfg.min_depth

    def __call__(self, frames: jax.Array, ctx: Alignment, state: LSTMState | None):
        """Returns (`disp`, `depth`) lists over scales, finest first, `(B, N, H_s, W_s, 1)`, the
        ConvLSTM state and the layers' statistics."""
        skips, state, enc_stats = run_encoder(self.encoder, (frames - IMAGE_MEAN) / IMAGE_STD, ctx, state, self.remat)
        sig, dec_stats = self.decoder(skips, frames.shape[2:4], ctx)
        disp = [self.disp_min + (self.disp_max - self.disp_min) * s for s in sig]
        return disp, [1.0 / d for d in disp], state, enc_stats | dec_stats
