"""The VO network's Flax boundary: pure `init` / `apply` over plain pytrees.

This is the only module that touches Flax objects. `init` builds the NNX modules once and
splits them into a static `graphdef` and a plain nested dict of parameters; `apply` merges
them inside the caller's trace, runs the network, and returns everything that changed as
values: outputs, feature statistics (section 4.3) and ConvLSTM carry (section 4.2).

Shapes: `frames` `(B, N, H, W, 3)` in [0, 1] at `model.height x width`; with
`model.input_downsample = f > 1` the sub-networks run on the window area-averaged to
`(H / f, W / f)` and their disparities and masks come back upsampled to `(H, W)` (bilinear), so
everything outside this module sees one resolution; statistics `{layer: FeatureStats}` with `(B,)`
leaves per stream (`()` for the source statistics `F_s`); carry `{'depth': LSTMState,
'pose': LSTMState}` (empty when ConvLSTM is off).
"""

from __future__ import annotations

from typing import Any

import chex
import jax
import jax.numpy as jnp
from flax import nnx

from jaxvo.config import ModelConfig
from jaxvo.geometry.sampling import area_downsample
from jaxvo.nets import statistics
from jaxvo.nets.conv_lstm import zeros_state
from jaxvo.nets.depth_net import DepthNet
from jaxvo.nets.encoders import encoder_class
from jaxvo.nets.feature_align import AlignedNorm
from jaxvo.nets.mask_net import MaskNet
from jaxvo.nets.pose_net import PoseNet
from jaxvo.nets.statistics import Alignment, FeatureStats

Params = dict[str, Any]
Stats = dict[str, FeatureStats]


class VONet(nnx.Module):
    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        if len(cfg.depth_channels) < cfg.num_scales or len(cfg.mask_channels) < cfg.num_scales:
            raise ValueError(
                f"model.num_scales={cfg.num_scales} needs at least as many depth and mask encoder "
                f"levels (have {len(cfg.depth_channels)} and {len(cfg.mask_channels)})")
        if cfg.window_len < 2:
            raise ValueError(f"model.window_len={cfg.window_len}: a window needs at least 2 frames")
        self.depth = DepthNet(cfg, rngs=rngs)
        self.pose = PoseNet(cfg, rngs=rngs)
        self.mask = MaskNet(cfg, rngs=rngs)


def _bilinear_up(x: jax.Array, f: int) -> jax.Array:
    """`(B, N, h, w, C)` -> `(B, N, f h, f w, C)`, bilinear (half-pixel centres, edges clamped)."""
    if f == 1:
        return x
    b, n, h, w, c = x.shape
    return jax.image.resize(x, (b, n, h * f, w * f, c), "linear")


def init(key: jax.Array, cfg: ModelConfig) -> tuple[nnx.GraphDef, Params, Stats]:
    """Initialises the network.

    Args:
        key: PRNG key for the weights.
        cfg: model configuration.

    Returns:
        `(graphdef, params, stats)`: static structure, parameters as a plain nested dict, and
        initial source statistics (zero mean, unit variance) for every normalisation layer.
    """
    model = VONet(cfg, rngs=nnx.Rngs(params=key))
    graphdef, state = nnx.split(model, nnx.Param)
    names = [node.name for _, node in nnx.iter_graph(model) if isinstance(node, AlignedNorm)]
    return graphdef, nnx.to_pure_dict(state), statistics.default_stats(names)


def init_carry(cfg: ModelConfig, batch: int) -> dict:
    """Zero ConvLSTM state at the bottom of the DepthNet and PoseNet encoders (shapes from the encoder)."""
    if not cfg.conv_lstm:
        return {}
    shapes = encoder_class(cfg.encoder).feature_shapes
    h, w = cfg.network_size
    return {
        "depth": zeros_state(batch, *shapes(cfg.depth_channels, h, w)[-1]),
        "pose": zeros_state(batch, *shapes(cfg.pose_channels, h, w)[-1]),
    }


def apply(graphdef, params: Params, stats: Stats, frames: jax.Array, carry: dict, *, beta, carry_index: int = 0,
          align: str = "window", downsample: int = 1):
    """Predicts depth of every frame and the relative pose of every consecutive pair.

    Args:
        graphdef: from `init` (static).
        params: parameters.
        stats: per-stream feature statistics `F_{i-1}` (`(B,)` leaves); `stream_stats(F_s, B)`
            at the start of a stream.
        frames: `(B, N, H, W, 3)` window in stream order, values in [0, 1].
        carry: ConvLSTM state before the window (`init_carry` at the start of a stream).
        beta: feature-alignment rate; 1.0 is plain LayerNorm (training on the source domain).
        carry_index: frame (and pair) after which statistics and carry are handed to the next
            window: `stride - 1` for windows `stride` frames apart (statistics: `align="frame"` only).
        align: `"window"` (one Eq. 6 update per window) or `"frame"` (statistics.py).
        downsample: `model.input_downsample` (static; not part of the graphdef, so a model
            pretrained with one factor runs with another).

    Returns:
        `(outputs, stats, carry)`. outputs: `disp` and `depth` lists over scales (finest first)
        of `(B, N, H_s, W_s, 1)` (depth in m; `H_0 = H` whatever `model.input_downsample`), `pose` `(B, N - 1, 6)` vectors of `T_prev_cur`,
        `observed` the batch-mean per-layer statistics (to collect `F_s`).
    """
    chex.assert_rank(frames, 5)
    model = nnx.merge(graphdef, params)
    ctx = Alignment(stats, beta, carry_index, statistics.check_unit(align))
    f = downsample
    small = area_downsample(frames, f)
    disp, depth, depth_state, depth_stats = model.depth(small, ctx, carry.get("depth"))
    pose, pose_state, pose_stats = model.pose(small, disp[0], ctx, carry.get("pose"))
    if f > 1:  # disparity is what is interpolated (monodepth2), depth follows from it
        disp = [_bilinear_up(d, f) for d in disp]
        depth = [1.0 / d for d in disp]
    new_carry = {"depth": depth_state, "pose": pose_state} if carry else {}
    carried, observed = _split(depth_stats | pose_stats)
    outputs = {"disp": disp, "depth": depth, "pose": pose, "observed": observed}
    return outputs, {**stats, **carried}, new_carry


def apply_mask(graphdef, params: Params, stats: Stats, inputs: jax.Array, *, beta, carry_index: int = 0,
               align: str = "window", downsample: int = 1):
    """MaskNet on `(B, N - 1, H, W, 9)` residual inputs -> (`{'mask': [...], 'observed': ...}`, stats).

    With `model.input_downsample = f` it sees the inputs area-averaged by f and its masks come
    back upsampled by f, as `apply`'s disparities."""
    chex.assert_rank(inputs, 5)
    model = nnx.merge(graphdef, params)
    ctx = Alignment(stats, beta, carry_index, statistics.check_unit(align))
    f = downsample
    masks, mask_stats = model.mask(area_downsample(inputs, f), ctx)
    masks = [_bilinear_up(m, f) for m in masks]
    carried, observed = _split(mask_stats)
    return {"mask": masks, "observed": observed}, {**stats, **carried}


def _split(collected: dict) -> tuple[Stats, Stats]:
    """`{layer: LayerStats}` -> (`{layer: carried F_i}`, `{layer: observed F_hat}`)."""
    return ({k: v.carried for k, v in collected.items()}, {k: v.observed for k, v in collected.items()})


def num_params(params: Params, prefix: str | None = None) -> int:
    """Number of scalars in `params` (or in its top-level sub-network `prefix`)."""
    tree = params if prefix is None else params[prefix]
    return sum(int(jnp.size(x)) for x in jax.tree.leaves(tree))
