"""`loss.depth_scale_anchor`: a pull of each depth map's log geometric mean toward a reference
(`jaxvo.meta.task.depth_scale_pull`), against a hand-computed case and by directional
derivatives; its place in the window's loss; and its run-time setting `adapt.depth_scale_anchor`."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxvo import config
from jaxvo.meta.online import run_time_config
from jaxvo.meta.task import depth_scale_pull, log_scale, task_loss


def test_the_pull_of_maps_of_known_scale_is_the_hand_computed_one():
    """Maps `c_bn * u` with u of geometric mean 1: the pull is `mean (log c - r)^2`; it moves
    only with the maps' scales, and its gradient descent brings each scale toward its reference."""
    rng = np.random.default_rng(0)
    u = rng.uniform(0.5, 2.0, (2, 3, 4, 5, 1))
    u = u / np.exp(np.log(u).mean(axis=(2, 3, 4), keepdims=True))  # geometric mean 1 per map
    c = np.array([[1.0, 2.0, 4.0], [0.5, 3.0, 1.5]])
    r = np.log(np.array([[1.0, 1.0, 2.0], [1.0, 3.0, 1.0]]))
    d = jnp.asarray(c[:, :, None, None, None] * u, jnp.float32)
    np.testing.assert_allclose(log_scale(d), np.log(c), atol=1e-5)
    want = np.mean((np.log(c) - r) ** 2)  # (0 + ln2^2 + ln2^2 + ln2^2 + 0 + ln1.5^2) / 6
    np.testing.assert_allclose(depth_scale_pull(d, jnp.asarray(r, jnp.float32)), want, rtol=1e-5)
    assert depth_scale_pull(d, log_scale(d)) < 1e-10  # at its reference: no pull
    f = lambda x: depth_scale_pull(x, jnp.asarray(r, jnp.float32))  # noqa: E731
    # along a direction of zero mean log per map (the shape only) the pull does not change
    v = rng.normal(size=d.shape)
    v = jnp.asarray(v - v.mean(axis=(2, 3, 4), keepdims=True), jnp.float32) * d
    _, along_shape = jax.jvp(f, (d,), (v,))
    assert abs(float(along_shape)) < 1e-6
    # along one map's scale: d/de of ((log c + e) - r)^2 / 6 = 2 (log c - r) / 6
    one_map = jnp.zeros_like(d).at[0, 2].set(d[0, 2])
    _, along_scale = jax.jvp(f, (d,), (one_map,))
    np.testing.assert_allclose(along_scale, 2 * (np.log(4.0) - np.log(2.0)) / 6, rtol=1e-4)
    # the reference is a constant: no gradient flows into it
    g_ref = jax.grad(lambda ref: depth_scale_pull(d, ref))(jnp.asarray(r, jnp.float32))
    np.testing.assert_array_equal(g_ref, 0.0)


def test_the_window_loss_adds_the_weighted_pull_and_needs_the_reference(micro_net, loss_task):
    """With a weight `a` the window's loss is the plain loss plus `a` times the pull of its
    full-resolution depth (`aux['depth']`) toward `depth_ref`; without `depth_ref` it is refused;
    `adapt.depth_scale_anchor` sets the weight at run time."""
    cfg, graphdef, params, state, window = micro_net
    plain, anchored = loss_task(cfg, graphdef), loss_task(cfg, graphdef, depth_scale_anchor=2.5)
    with pytest.raises(ValueError, match="depth_ref"):
        task_loss(params, state, window, anchored)
    (l0, aux0), g0 = jax.value_and_grad(lambda th: task_loss(th, state, window, plain), has_aux=True)(params)
    ref = log_scale(aux0["depth"]) + jnp.asarray([[0.3, -0.2, 0.1]], jnp.float32)[:, :cfg.model.window_len]
    (l1, aux1), g1 = jax.value_and_grad(lambda th: task_loss(th, state, {**window, "depth_ref": ref}, anchored),
                                        has_aux=True)(params)
    pull = float(np.mean(np.asarray(ref - log_scale(aux0["depth"])) ** 2))
    np.testing.assert_allclose(l1, float(l0) + 2.5 * pull, rtol=1e-5)
    np.testing.assert_allclose(aux1["terms"]["depth_scale_anchor"], pull, rtol=1e-5)
    # the pull changes the gradient
    diff = max(float(jnp.abs(a - b).max()) for a, b in zip(jax.tree.leaves(g1), jax.tree.leaves(g0)))
    assert diff > 1e-6
    assert run_time_config(cfg).loss.depth_scale_anchor == 0.0
    assert run_time_config(config.override(cfg, ["adapt.depth_scale_anchor=0.5"])).loss.depth_scale_anchor == 0.5
    with pytest.raises(ValueError, match="adapt.depth_scale_anchor"):
        config.override(cfg, ["adapt.depth_scale_anchor=-1"])
