"""Rematerialisation of the encoders (`model.remat`): activation memory against backward time.

`"encoders"` runs each encoder (DepthNet's, PoseNet's, MaskNet's) under `jax.checkpoint` with
the `nothing_saveable` policy: the backward keeps the encoder's inputs and outputs (the skips,
which the decoders need anyway) and recomputes everything in between (each level's stride-2
layer, pre-normalisation convolutions, ReLU masks, the ConvLSTM's gates). The forward values
and the gradients are those of `"none"`; only memory and time change. In the exact meta step
the recomputation happens inside the Hessian-vector product as well.
"""

from __future__ import annotations

import jax

from jaxvo.modes import REMAT


def run_encoder(encoder, x: jax.Array, ctx, state, remat: str):
    """`encoder(x, ctx, state)` (an encoder of jaxvo/nets/encoders/), rematerialised by `remat`."""
    if remat not in REMAT:
        raise ValueError(f"model.remat={remat!r}: expected one of {', '.join(map(repr, REMAT))}")
    if remat == "none":
        return encoder(x, ctx, state)
    run = jax.checkpoint(lambda x, state: encoder(x, ctx, state), policy=jax.checkpoint_policies.nothing_saveable)
    return run(x, state)
