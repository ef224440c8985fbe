"""The epipolar loss (`loss.lambda_e`) against hand-computed Sampson distances and exact
two-view geometry, and its correspondences on a rendered pair of known motion."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxvo import config
from jaxvo.geometry import pose_vec_to_matrix
from jaxvo.losses.epipolar import epipolar_loss, essential, sampson_sq

K = np.array([[50.0, 0, 48.0], [0, 50.0, 16.0], [0, 0, 1]], np.float32)


def test_sampson_distance_by_hand():
    """Baseline along x, no rotation: a vertical offset d of the match is split between the two
    views, so the Sampson distance is |d| / sqrt(2); a match along the epipolar line is 0."""
    T = jnp.eye(4).at[0, 3].set(2.0)[None]  # |t| does not matter: E uses t / |t|
    d = 0.3
    x_cur = jnp.array([[[0.0, 0.0, 1.0], [0.2, 0.1, 1.0]]])
    x_prev = jnp.array([[[0.0, d, 1.0], [0.7, 0.1, 1.0]]])
    d2 = np.asarray(sampson_sq(essential(T), x_prev, x_cur))[0]
    np.testing.assert_allclose(d2, [d**2 / 2, 0.0], atol=1e-7)


def _two_view(vec, n=50, seed=0):
    """Pixel matches of random points in front of both cameras of `T_prev_cur(vec)`."""
    rng = np.random.default_rng(seed)
    X_cur = np.stack([rng.uniform(-8, 8, n), rng.uniform(-2, 2, n), rng.uniform(4, 40, n)], 1)
    T = np.asarray(pose_vec_to_matrix(jnp.asarray(vec, jnp.float32)), np.float64)
    X_prev = X_cur @ T[:3, :3].T + T[:3, 3]
    uv = lambda X: (X @ K.T)[:, :2] / X[:, 2:]  # noqa: E731
    return np.concatenate([uv(X_prev), uv(X_cur)], 1).astype(np.float32)[None]


def test_true_pose_has_zero_loss_and_the_gradient_points_to_it():
    truth = np.array([0.002, 0.02, -0.001, 0.05, 0.0, 0.9], np.float32)  # a 1.1-degree turn
    matches = _two_view(truth)
    w = jnp.ones(matches.shape[:2])
    Ks = jnp.asarray(K)[None]
    loss = lambda v: epipolar_loss(pose_vec_to_matrix(v)[None], jnp.asarray(matches), w, Ks)  # noqa: E731
    assert float(loss(jnp.asarray(truth))) < 1e-4
    # Scale of the translation does not matter; a yaw error does.
    assert float(loss(jnp.asarray(truth * np.array([1, 1, 1, 3, 3, 3], np.float32)))) < 1e-4
    off = truth.copy()
    off[1] -= 0.01
    assert float(loss(jnp.asarray(off))) > 20 * float(loss(jnp.asarray(truth))) + 1e-3
    g = np.asarray(jax.grad(loss)(jnp.asarray(off)))
    assert g[1] < 0  # -grad raises the yaw back toward the truth
    # Padding (weight 0) contributes nothing; no matches at all gives 0.
    np.testing.assert_allclose(float(epipolar_loss(pose_vec_to_matrix(jnp.asarray(off))[None], jnp.asarray(matches),
                                                   jnp.zeros_like(w), Ks)), 0.0)


def test_correspondences_of_a_rendered_pair_fit_its_true_motion():
    from jaxvo.classical.correspondences import window_matches
    from jaxvo.data import load_window
    from jaxvo.data.synth import open_synth
    from jaxvo.geometry import matrix_to_euler
    from jaxvo.poses.se3 import relative_poses

    size = (32, 96)
    seq = open_synth("town_sunny", "00", frames=40, size=size, seed=0)
    win = load_window(seq, np.arange(20, 24), size)
    pts, w = window_matches(win["images"], win["K"], 32)
    assert pts.shape == (3, 32, 4) and w.shape == (3, 32)
    assert (w.sum(1) >= 8).all()
    rel = relative_poses(seq.gt_poses)[20:23]
    vec = np.concatenate([np.asarray(jax.vmap(matrix_to_euler)(jnp.asarray(rel[:, :3, :3]))), rel[:, :3, 3]], 1)
    Ks = jnp.repeat(jnp.asarray(win["K"])[None], 3, axis=0)
    at_truth = float(epipolar_loss(jnp.asarray(rel, jnp.float32), jnp.asarray(pts), jnp.asarray(w), Ks))
    turned = vec.copy()
    turned[:, 1] += np.radians(2.0)
    off = float(epipolar_loss(pose_vec_to_matrix(jnp.asarray(turned, jnp.float32)), jnp.asarray(pts),
                              jnp.asarray(w), Ks))
    assert at_truth < 0.5 * off, (at_truth, off)


def test_epipolar_switch_in_task_loss_and_split_window(micro):
    from jaxvo.meta.task import Task, initial_state, task_loss
    from jaxvo.nets import model
    from jaxvo.train.pretrain import split_window

    assert all(p().loss.lambda_e == 0 for p in config.PRESETS.values())
    with pytest.raises(ValueError, match="loss.epipolar_matches"):
        config.override(config.tiny(), ["loss.epipolar_matches=4"])
    cfg = config.override(config.tiny(), ["loss.lambda_e=1.0", "loss.epipolar_matches=8", *micro])
    m, n, s = cfg.model, cfg.model.window_len, config.train_stride(cfg)
    rng = np.random.default_rng(0)
    batch = {"images": rng.uniform(size=(1, n + s, m.height, m.width, 3)).astype(np.float32),
             "K": np.array([[[20.0, 0, 16], [0, 20.0, 8], [0, 0, 1]]], np.float32),
             "matches": rng.uniform(0, 16, size=(1, n + s - 1, 8, 4)).astype(np.float32),
             "match_weight": np.ones((1, n + s - 1, 8), np.float32)}
    batch["matches"][:, :, :, 0] = np.arange(n + s - 1)[None, :, None]  # tag each pair
    d_i, d_next = split_window(batch, cfg)
    assert d_i["matches"].shape == (1, n - 1, 8, 4)
    np.testing.assert_array_equal(d_next["matches"][0, :, 0, 0], np.arange(s, s + n - 1))

    graphdef, params, stats = model.init(jax.random.PRNGKey(0), m)
    task = Task.bind(graphdef, cfg, beta=1.0, carry_index=1)
    window = jax.tree.map(jnp.asarray, d_i)
    step = jax.jit(jax.value_and_grad(task_loss, has_aux=True), static_argnums=3)
    (loss, aux), g = step(params, initial_state(stats, cfg, 1), window, task)
    assert "epipolar" in aux["terms"] and float(aux["terms"]["epipolar"]) > 0
    assert np.isfinite(float(loss)) and all(np.all(np.isfinite(x)) for x in jax.tree.leaves(g))
    with pytest.raises(ValueError, match="match_weight"):
        task_loss(params, initial_state(stats, cfg, 1), {"images": window["images"], "K": window["K"]}, task)
