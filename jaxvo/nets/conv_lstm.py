"""Convolutional LSTM (section 4.2), run over a window's frames with `jax.lax.scan`."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from flax import nnx


class LSTMState(NamedTuple):
    """Hidden and cell state, `(B, h, w, C)` each."""

    h: jax.Array
    c: jax.Array


def zeros_state(batch: int, height: int, width: int, channels: int, dtype=jnp.float32) -> LSTMState:
    z = jnp.zeros((batch, height, width, channels), dtype)
    return LSTMState(z, z)


class ConvLSTM(nnx.Module):
    """ConvLSTM cell: gates `i, f, o, g = conv([x_t, h_{t-1}])`; `c_t = f c + i g`; `h_t = o tanh(c_t)`.

    Gate pre-activations are not normalised: LayerNorm statistics in the recurrence would tie
    the cell's memory to the feature alignment; the layers around the cell are normalised.
    """

    def __init__(self, channels: int, kernel: int, *, unroll: bool = False, rngs: nnx.Rngs):
        self.gates = nnx.Conv(2 * channels, 4 * channels, (kernel, kernel), padding="SAME", rngs=rngs)
        self.channels = channels
        # `model.lstm_unroll`: the scan's steps as straight-line code (`lax.scan(unroll=True)`), the
        # same function; on XLA:CPU the train step is faster (benchmarks/RESULTS.md).
        self.unroll = unroll

    def step(self, state: LSTMState, x: jax.Array, weights=None) -> tuple[LSTMState, jax.Array]:
        """One time step: `x` `(B, h, w, C)` -> (new state, `h_t`)."""
        kernel, bias = weights if weights is not None else (self.gates.kernel[...], self.gates.bias[...])
        z = jax.lax.conv_general_dilated(
            jnp.concatenate([x, state.h], axis=-1), kernel, (1, 1), "SAME",
            dimension_numbers=("NHWC", "HWIO", "NHWC")) + bias
        i, f, o, g = jnp.split(z, 4, axis=-1)
        # +1 on the forget gate at init keeps memory early in training (Jozefowicz et al.).
        c = jax.nn.sigmoid(f + 1.0) * state.c + jax.nn.sigmoid(i) * jnp.tanh(g)
        h = jax.nn.sigmoid(o) * jnp.tanh(c)
        return LSTMState(h, c), h

    def __call__(self, x: jax.Array, state: LSTMState, carry_index: int) -> tuple[jax.Array, LSTMState]:
        """Runs the cell over the window.

        Args:
            x: `(B, N, h, w, C)` features in stream order.
            state: state before the window's first frame.
            carry_index: the frame after which the state is handed to the next window.

        Returns:
            `(B, N, h, w, C)` hidden states, and the state after frame `carry_index`.
        """

        # The scanned body closes over plain arrays, not over the NNX module.
        weights = (self.gates.kernel[...], self.gates.bias[...])

        def body(s, x_t):
            s, h = self.step(s, x_t, weights)
            return s, (h, s)

        _, (hs, states) = jax.lax.scan(body, state, jnp.swapaxes(x, 0, 1), unroll=self.unroll)
        carried = LSTMState(states.h[carry_index], states.c[carry_index])
        return jnp.swapaxes(hs, 0, 1), carried
