"""SC-SfMLearner's geometry-consistency term (`loss.lambda_gc`) against hand-computed depth
differences, exact plane geometry, and inside the window loss."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxvo import config
from jaxvo.geometry import pose_vec_to_matrix
from jaxvo.losses.depth_consistency import depth_consistency_loss, depth_difference

H, W = 12, 20
K = jnp.array([[[16.0, 0, 9.5], [0, 16.0, 5.5], [0, 0, 1]]])


def _const(value):
    return jnp.full((1, H, W, 1), value, jnp.float32)


def test_depth_difference_by_hand():
    """The source camera 1 m behind the target (`T_src_tgt` moves points +1 m in z): a point at
    2 m is at 3 m in the source. A source map of 3 m agrees (0); one of 2 m gives
    |3 - 2| / (3 + 2) = 0.2 at every pixel, all of which stay in view (they move to the centre)."""
    T = jnp.eye(4).at[2, 3].set(1.0)[None]
    diff, valid = depth_difference(_const(2.0), _const(2.0), T, K)
    assert float(valid.min()) == 1.0
    np.testing.assert_allclose(np.asarray(diff), 0.2, atol=1e-6)
    assert float(depth_consistency_loss(_const(2.0), _const(3.0), T, K)) < 1e-6
    np.testing.assert_allclose(float(depth_consistency_loss(_const(2.0), _const(2.0), T, K)), 0.2, atol=1e-6)


def _plane_depth(n, d, K_):
    """z-depth of every pixel of the plane `n . X = d` (camera coordinates)."""
    v, u = np.meshgrid(np.arange(H, dtype=np.float64), np.arange(W, dtype=np.float64), indexing="ij")
    rays = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(K_).T
    return (d / (rays @ n))[None, ..., None].astype(np.float32)


def test_a_plane_seen_from_two_poses_is_consistent_and_scale_free():
    """A tilted plane in both cameras of a turning, advancing pose: the two true depth maps agree
    through the true pose (bilinear interpolation only), disagree through a wrong translation, and
    the value is the same when depth and translation share another scale."""
    vec = np.array([0.01, 0.03, 0.0, 0.1, 0.0, 0.5], np.float32)  # T_src_tgt
    T = np.asarray(pose_vec_to_matrix(jnp.asarray(vec)), np.float64)
    n_tgt, d_tgt = np.array([0.0, -0.2, 1.0]) / np.linalg.norm([0.0, -0.2, 1.0]), 8.0
    # The same plane in the source camera: X_s = R X_t + t, so n_s = R n_t, d_s = d_t + n_s . t.
    n_src = T[:3, :3] @ n_tgt
    d_src = d_tgt + n_src @ T[:3, 3]
    K_ = np.asarray(K[0], np.float64)
    tgt, src = jnp.asarray(_plane_depth(n_tgt, d_tgt, K_)), jnp.asarray(_plane_depth(n_src, d_src, K_))
    loss = lambda v, scale=1.0: float(depth_consistency_loss(
        tgt * scale, src * scale, pose_vec_to_matrix(jnp.asarray(v))[None], K))
    right = loss(vec)
    assert right < 2e-4
    wrong = vec * np.array([1, 1, 1, 1, 1, 1.6], np.float32)
    assert loss(wrong) > 20 * right + 5e-3
    scaled = vec * np.array([1, 1, 1, 3, 3, 3], np.float32)
    np.testing.assert_allclose(loss(scaled, 3.0), right, atol=1e-6)
    g = jax.grad(lambda v: depth_consistency_loss(tgt, src, pose_vec_to_matrix(v)[None], K))(jnp.asarray(wrong))
    assert np.all(np.isfinite(np.asarray(g))) and float(g[5]) > 0  # -grad shortens tz toward the truth


def test_nothing_in_view_gives_zero_and_finite_gradients():
    T = jnp.eye(4).at[0, 3].set(100.0)[None]  # every point leaves the source image
    f = lambda d: depth_consistency_loss(d, _const(1.0), T, K)
    assert float(f(_const(2.0))) == 0.0
    assert np.all(np.isfinite(np.asarray(jax.grad(f)(_const(2.0)))))


def test_depth_consistency_switch_in_task_loss(micro):
    from jaxvo.meta.task import Task, initial_state, task_loss
    from jaxvo.nets import model

    assert all(p().loss.lambda_gc == 0 for p in config.PRESETS.values())
    with pytest.raises(ValueError, match="loss.lambda_gc"):
        config.override(config.tiny(), ["loss.lambda_gc=-1.0"])
    on = config.override(config.tiny(), [*micro, "loss.lambda_gc=0.5"])
    m, n = on.model, on.model.window_len
    rng = np.random.default_rng(0)
    window = {"images": jnp.asarray(rng.uniform(size=(1, n, m.height, m.width, 3)), jnp.float32),
              "K": jnp.array([[[20.0, 0, 16], [0, 20.0, 8], [0, 0, 1]]])}
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), m)
    state = initial_state(stats, on, 1)
    task = Task.bind(graphdef, on, beta=1.0, carry_index=1)
    step = jax.jit(jax.value_and_grad(task_loss, has_aux=True), static_argnums=3)
    (loss, aux), g = step(params, state, window, task)
    gc = float(aux["terms"]["depth_consistency"])
    assert 0 < gc < 1
    t = aux["terms"]  # the loss without the switch is the section 4.4 terms' weighted sum
    base = on.loss.lambda_a * float(t["appearance"]) + on.loss.lambda_r * float(t["smoothness"])
    np.testing.assert_allclose(float(loss), base + 0.5 * gc, rtol=1e-5)
    assert all(np.all(np.isfinite(x)) for x in jax.tree.leaves(g))
