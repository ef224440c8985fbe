"""`jaxvo.meta.task.mirrored_forward` (`adapt.refine_mirror`): the network's depth and poses of
the window mirrored left-right, mirrored back.

Mirroring the window first must give the plain forward's depth and poses, mirrored: the two flips are
then each other's inverse, whatever the weights. A flip along the wrong axis, or a stream
ConvLSTM carry left unmirrored, breaks the equality (the random network is not symmetric, which
the last assertion checks, so the test can fail)."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxvo.geometry import pose_vec_to_matrix
from jaxvo.meta.task import MIRROR, StreamState, Task, mirrored_forward, task_loss


@pytest.fixture(scope="module")
def net(micro_net):
    return micro_net


def _mirror(window):
    return {**window, "images": window["images"][:, :, :, ::-1]}


@pytest.mark.parametrize("lstm_state", ["window", "stream"])
def test_mirrored_forward_of_the_mirrored_window_is_the_plain_depth_mirrored(net, lstm_state):
    cfg, graphdef, params, state, window = net
    cfg = dataclasses.replace(cfg, meta=dataclasses.replace(cfg.meta, lstm_state=lstm_state))
    task = Task.bind(graphdef, cfg, beta=0.5, carry_index=0)
    if lstm_state == "stream":  # a carry that is not zero, so that its mirroring matters
        _, aux = task_loss(params, state, window, task)
        state = StreamState(state.stats, aux["state"].carry)
        assert max(float(jnp.abs(x).max()) for x in jax.tree.leaves(state.carry)) > 1e-4
        mirrored_state = StreamState(state.stats, jax.tree.map(lambda x: x[:, :, ::-1], state.carry))
    else:
        mirrored_state = state
    _, aux = task_loss(params, state, window, task)
    plain = np.asarray(aux["depth"])  # (B, N, H, W, 1)
    got, pose = mirrored_forward(params, mirrored_state, _mirror(window), task)
    assert got.shape == plain.shape and pose.shape == aux["pose"].shape
    np.testing.assert_allclose(np.asarray(got), plain[:, :, :, ::-1], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.asarray(pose), np.asarray(aux["pose"] * jnp.asarray(MIRROR)), rtol=1e-4, atol=1e-7)
    # the network is not left-right symmetric: the mirrored outputs of the window itself differ
    other, other_pose = map(np.asarray, mirrored_forward(params, state, window, task))
    assert np.abs(other - plain).max() > 1e-4 * np.abs(plain).max()
    assert np.abs(other_pose - np.asarray(aux["pose"])).max() > 1e-6


def test_mirror_of_a_pose_vector_is_m_t_m():
    """`MIRROR` on `(rx, ry, rz, tx, ty, tz)` is the conjugation by `M = diag(-1, 1, 1)`."""
    vec = jnp.array([0.03, -0.05, 0.02, 0.4, -0.1, 1.2])
    M = jnp.diag(jnp.array([-1.0, 1.0, 1.0, 1.0]))
    np.testing.assert_allclose(pose_vec_to_matrix(vec * jnp.asarray(MIRROR)), M @ pose_vec_to_matrix(vec) @ M, atol=1e-6)
