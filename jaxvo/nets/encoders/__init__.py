"""Encoder backbones, one module each, chosen by `model.encoder` (a module name here).

An encoder module defines `Encoder`, an `nnx.Module` built as

    Encoder(cin, channels, kernels, name, *, lstm_kernel, use_lstm, eps, rngs, lstm_unroll=False)

with `__call__(x (B, N, H, W, cin), ctx, state) -> (features, state, stats)`: per-level
features, finest first, `(B, N, h_l, w_l, channels[l])`, the ConvLSTM state carried after
`ctx.carry_index` (None without ConvLSTM), and its layers' `LayerStats` by name (`ctx` is the
pass's `statistics.Alignment`). Its static `feature_shapes(channels, height, width)`
gives `[(h_l, w_l, c_l), ...]` without building anything: the decoders and the ConvLSTM's zero
state (`model.init_carry`) read their shapes from it. DepthNet, PoseNet and MaskNet all build
their encoders through `encoder_class`, so a new backbone (say a ResNet-18 as monodepth2's) is
one new file here plus `--set model.encoder=<file name>`.
"""

from __future__ import annotations

import importlib
import pkgutil


def names() -> tuple[str, ...]:
    """The encoder modules of this package (what `model.encoder` may name)."""
    return tuple(sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_")))


def encoder_class(name: str) -> type:
    """The `Encoder` class of `jaxvo.nets.encoders.<name>`."""
    if name not in names():
        raise ValueError(f"model.encoder={name!r}: expected one of {', '.join(names())} (jaxvo/nets/encoders/)")
    return importlib.import_module(f"{__name__}.{name}").Encoder
