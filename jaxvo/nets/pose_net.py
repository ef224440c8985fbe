"""PoseNet: stacked images and depths of consecutive frames -> 6-DoF relative pose (section 5.1).

The input of pair t is `[I_{t-1}, I_t, D_{t-1}, D_t]` (8 channels; depths as mean-normalised
disparity so that the input does not depend on the monocular scale), and with
`model.pose_coords` each pixel's normalised column and row (10 channels; CoordConv). A shared convolutional
encoder with a ConvLSTM over the window's N - 1 pairs splits into two branches, each a conv
layer, global average pooling and fully connected layers: one regresses the 3 Euler angles,
the other the 3 translations of `T_prev_cur` (= `T^{t-1}_t` of Eq. 1).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from jaxvo.config import ModelConfig
from jaxvo.nets.conv_lstm import LSTMState
from jaxvo.nets.depth_net import IMAGE_MEAN, IMAGE_STD
from jaxvo.nets.encoders import encoder_class
from jaxvo.nets.layers import Collected, ConvNorm, DenseNorm
from jaxvo.nets.remat import run_encoder
from jaxvo.nets.statistics import Alignment


def pixel_coords(height: int, width: int) -> jax.Array:
    """`(H, W, 2)` CoordConv channels: each pixel centre's column and row, scaled to [-1, 1]."""
    u = jnp.linspace(-1.0, 1.0, width)
    v = jnp.linspace(-1.0, 1.0, height)
    return jnp.stack(jnp.meshgrid(u, v), axis=-1)


class _Branch(nnx.Module):
    """Conv -> global average pool -> FC + LN + ReLU -> FC(3), with no activation on the output."""

    def __init__(self, cin: int, hidden: int, name: str, *, eps: float, rngs: nnx.Rngs):
        self.conv = ConvNorm(cin, cin, 3, 1, f"{name}.conv", eps=eps, rngs=rngs)
        self.fc = DenseNorm(cin, hidden, f"{name}.fc", eps=eps, rngs=rngs)
        self.out = nnx.Linear(hidden, 3, rngs=rngs)

    def __call__(self, x: jax.Array, ctx: Alignment) -> tuple[jax.Array, Collected]:
        y, conv_stats = self.conv(x, ctx)
        hidden, fc_stats = self.fc(jnp.mean(y, axis=(2, 3)), ctx)  # pooled (B, N-1, C)
        return self.out(hidden), conv_stats | fc_stats


class PoseNet(nnx.Module):
    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        kw = dict(eps=cfg.norm_eps, rngs=rngs)
        self.coords = cfg.pose_coords
        self.remat = cfg.remat
        self.encoder = encoder_class(cfg.encoder)(10 if cfg.pose_coords else 8, cfg.pose_channels, cfg.pose_kernels, "pose",
                               lstm_kernel=cfg.lstm_kernel, use_lstm=cfg.conv_lstm,
                               lstm_unroll=cfg.lstm_unroll, **kw)
        c = cfg.pose_channels[-1]
        self.rotation = _Branch(c, cfg.pose_hidden, "pose.rot", **kw)
        self.translation = _Branch(c, cfg.pose_hidden, "pose.trans", **kw)
        self.scale = cfg.pose_scale

    def __call__(self, frames: jax.Array, disp: jax.Array, ctx: Alignment, state: LSTMState | None):
        """Relative poses of consecutive frames.

        Args:
            frames: `(B, N, H, W, 3)` images in [0, 1].
            disp: `(B, N, H, W, 1)` predicted disparity at full resolution.
            ctx: the pass's statistics (pairs are the time axis: N - 1 steps).
            state: ConvLSTM state before the first pair.

        Returns:
            `(B, N - 1, 6)` pose vectors `(rx, ry, rz, tx, ty, tz)` of `T_prev_cur` for pairs
            `(t - 1, t)`, t = 1 .. N - 1, the carried ConvLSTM state and the layers' statistics.
        """
        images = (frames - IMAGE_MEAN) / IMAGE_STD
        nd = disp / jnp.mean(disp, axis=(2, 3, 4), keepdims=True)
        x = jnp.concatenate([images[:, :-1], images[:, 1:], nd[:, :-1], nd[:, 1:]], axis=-1)
        if self.coords:
            x = jnp.concatenate([x, jnp.broadcast_to(pixel_coords(*x.shape[2:4]), (*x.shape[:4], 2))], axis=-1)
        skips, state, stats = run_encoder(self.encoder, x, ctx, state, self.remat)
        rot, rot_stats = self.rotation(skips[-1], ctx)
        trans, trans_stats = self.translation(skips[-1], ctx)
        vec = jnp.concatenate([rot, trans], axis=-1)
        return self.scale * vec, state, stats | rot_stats | trans_stats
