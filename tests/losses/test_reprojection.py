"""monodepth2's per-pixel minimum reprojection and auto-masking (issue 12's loss switches),
against hand-computed cases; the switches are off in every preset."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxvo import config
from jaxvo.config import LossConfig
from jaxvo.losses import ScaleTerms, self_supervised_loss
from jaxvo.losses.reprojection import auto_mask, min_reprojection_loss, photometric_error
from jaxvo.meta.task import _both_neighbours

H, W = 6, 8
L1_ONLY = dict(alpha_s=0.0)  # pe = |I_hat - I|_1 summed over the 3 channels: hand-computable


def _const(v, shape=(1, H, W, 3)):
    return jnp.full(shape, v, jnp.float32)


def test_photometric_error_is_the_appearance_mix_per_pixel():
    rng = np.random.default_rng(0)
    t, x = (jnp.asarray(rng.uniform(size=(2, H, W, 3)), jnp.float32) for _ in range(2))
    np.testing.assert_allclose(photometric_error(t, x, **L1_ONLY)[..., 0], np.abs(np.asarray(x - t)).sum(-1), rtol=1e-6)
    np.testing.assert_allclose(photometric_error(t, x, alpha_s=0.0, l1="mean")[..., 0],
                               np.abs(np.asarray(x - t)).mean(-1), rtol=1e-6)
    assert photometric_error(t, t)[..., 0].max() < 1e-6


def test_min_reprojection_takes_the_better_neighbour_per_pixel():
    """Left half: candidate A is off by 0.1 per channel, B by 0.5; right half the other way.
    Each pixel takes 0.3 (3 x 0.1); where A is out of view it takes B's error; where both are
    out of view the pixel leaves the mean."""
    target = _const(0.2)
    left = (jnp.arange(W) < W // 2)[None, None, :, None]
    a = jnp.where(left, 0.3, 0.7) * jnp.ones((1, H, W, 3))
    b = jnp.where(left, 0.7, 0.3) * jnp.ones((1, H, W, 3))
    warped = jnp.stack([a, b], axis=1)  # (1, 2, H, W, 3)
    valid = jnp.ones((1, 2, H, W, 1))
    got = min_reprojection_loss(target, warped, valid, **L1_ONLY)
    np.testing.assert_allclose(got, 0.3, rtol=1e-5)

    # A out of view in row 0 (B's error there: 0.3 right, 1.5 left); both out of view in row 1.
    valid = valid.at[0, 0, 0].set(0.0).at[0, :, 1].set(0.0)
    errs = np.full((H, W), 0.3)
    errs[0, : W // 2] = 1.5
    keep = np.ones((H, W)); keep[1] = 0.0
    np.testing.assert_allclose(min_reprojection_loss(target, warped, valid, **L1_ONLY),
                               (errs * keep).sum() / keep.sum(), rtol=1e-5)


def test_auto_mask_drops_pixels_the_unwarped_neighbour_explains():
    """A static region (the source equals the target there) has identity error 0 < warped error:
    it leaves the mean, so only the moving region's error counts."""
    target = _const(0.2)
    top = (jnp.arange(H) < 2)[None, :, None, None]
    source = jnp.where(top, 0.2, 0.9) * jnp.ones((1, H, W, 3))  # static on the top 2 rows
    warped = _const(0.25)  # warped error 0.15 everywhere; identity error 0 (top), 2.1 (rest)
    mask = auto_mask(target, warped, source, **L1_ONLY)
    np.testing.assert_array_equal(np.asarray(mask[0, :, 0, 0]), [0, 0, 1, 1, 1, 1])

    # Through min_reprojection_loss (K = 1 and K = 2 with a missing neighbour): the same pixels.
    valid = jnp.ones((1, 1, H, W, 1))
    np.testing.assert_allclose(min_reprojection_loss(target, warped[:, None], valid, source[:, None], **L1_ONLY),
                               0.15, rtol=1e-5)
    pad = jnp.zeros_like(warped)[:, None]
    two = min_reprojection_loss(target, jnp.concatenate([warped[:, None], pad], 1),
                                jnp.concatenate([valid, jnp.zeros_like(valid)], 1),
                                jnp.concatenate([source[:, None], pad], 1), **L1_ONLY)
    np.testing.assert_allclose(two, 0.15, rtol=1e-5)  # the absent neighbour's zero image masks nothing


def test_automask_switch_in_the_pair_loss_by_hand():
    """`loss.automask` in `self_supervised_loss` (no MaskNet, no smoothness): the mean of the
    warped error over the pixels the identity does not explain."""
    target = _const(0.2)
    top = (jnp.arange(H) < 2)[None, :, None, None]
    source = jnp.where(top, 0.2, 0.9) * jnp.ones((1, H, W, 3))
    warped = jnp.where(top, 0.6, 0.25) * jnp.ones((1, H, W, 3))  # top error 1.2, rest 0.15
    valid = jnp.ones((1, H, W, 1))
    cfg = LossConfig(alpha_s=0.0, lambda_r=0.0, use_mask=False)
    terms = [ScaleTerms(target, warped, valid, None, jnp.ones((1, H, W, 1)), source=source)]
    plain, _ = self_supervised_loss(terms, cfg)
    masked, _ = self_supervised_loss(terms, dataclasses.replace(cfg, automask=True))
    np.testing.assert_allclose(plain, (2 * 1.2 + 4 * 0.15) / 6, rtol=1e-5)
    np.testing.assert_allclose(masked, 0.15, rtol=1e-5)


def test_both_neighbours_rebuild_each_frame_from_its_previous_and_next():
    """With the identity pose every frame's `t + 1` reconstruction is frame `t + 1` itself; the
    first frame has no previous and the last no next (valid 0 there)."""
    b, n = 1, 3
    rng = np.random.default_rng(1)
    img = jnp.asarray(rng.uniform(size=(b, n, H, W, 3)), jnp.float32)
    depth = jnp.full((b, n, H, W, 1), 5.0)
    T = jnp.tile(jnp.eye(4)[None], (b * (n - 1), 1, 1))
    K = jnp.asarray([[[4.0, 0, W / 2], [0, 4.0, H / 2], [0, 0, 1]]])
    prev = img[:, :-1].reshape(-1, H, W, 3)  # a stand-in for the forward warps
    Ks = jnp.repeat(K, n - 1, axis=0)
    terms = _both_neighbours(img, prev, jnp.ones((b * (n - 1), H, W, 1)), depth, 1.0 / depth, T, Ks)
    assert terms.warped.shape == (b * n, 2, H, W, 3) and terms.target.shape == (b * n, H, W, 3)
    v = np.asarray(terms.valid[..., 0]).reshape(n, 2, H, W)
    assert v[0, 0].max() == 0 and v[n - 1, 1].max() == 0 and v[1].min() == 1
    for t in range(n - 1):
        np.testing.assert_allclose(terms.warped[t, 1], img[0, t + 1], atol=1e-5)
        np.testing.assert_allclose(terms.source[t, 1], img[0, t + 1])
    for t in range(1, n):
        np.testing.assert_allclose(terms.warped[t, 0], img[0, t - 1])


def test_switches_are_off_in_the_presets_and_min_reprojection_needs_no_mask():
    for name, preset in config.PRESETS.items():
        lo = preset().loss
        assert not lo.min_reprojection and not lo.automask, name
    with pytest.raises(ValueError, match="loss.use_mask=False"):
        config.override(config.tiny(), ["loss.min_reprojection=True"])
    cfg = config.override(config.tiny(), ["loss.min_reprojection=True", "loss.use_mask=False", "loss.automask=True"])
    assert cfg.loss.min_reprojection and cfg.loss.automask


def test_min_reprojection_task_loss_has_finite_gradients():
    """The switch through the whole `task_loss` of the tiny network: finite loss and gradients."""
    from jaxvo.meta.task import Task, initial_state, task_loss
    from jaxvo.nets import model

    cfg = config.override(config.tiny(), ["loss.min_reprojection=True", "loss.use_mask=False", "loss.automask=True",
                                          "model.height=16", "model.width=32"])
    m = cfg.model
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), m)
    images = jax.random.uniform(jax.random.PRNGKey(1), (1, m.window_len, m.height, m.width, 3))
    K = jnp.asarray([[[40.0, 0, m.width / 2], [0, 40.0, m.height / 2], [0, 0, 1]]])
    task = Task.bind(graphdef, cfg, beta=1.0, carry_index=1)
    step = jax.jit(jax.value_and_grad(task_loss, has_aux=True), static_argnums=3)
    (loss, _), g = step(params, initial_state(stats, cfg, 1), {"images": images, "K": K}, task)
    assert np.isfinite(float(loss)) and all(np.all(np.isfinite(x)) for x in jax.tree.leaves(g))
