"""Appearance and smoothness losses against NumPy references and known answers."""

import dataclasses
import inspect

import chex
import jax
import jax.numpy as jnp
import numpy as np
from jax import enable_x64

from jaxvo.config import LossConfig
from jaxvo.geometry import inverse_warp, pose_vec_to_matrix
from jaxvo.losses import ScaleTerms, appearance_loss, self_supervised_loss, edge_aware_smoothness, mask_regulariser, ssim


def _ssim_numpy(x, y, window=5):
    """Direct per-pixel SSIM with reflect padding (independent of the JAX box filter)."""
    c1, c2 = 0.01**2, 0.03**2
    r = window // 2
    xp = np.pad(x, ((r, r), (r, r), (0, 0)), mode="reflect").astype(np.float64)
    yp = np.pad(y, ((r, r), (r, r), (0, 0)), mode="reflect").astype(np.float64)
    h, w, c = x.shape
    out = np.zeros((h, w, c))
    for i in range(h):
        for j in range(w):
            px, py = xp[i:i + window, j:j + window], yp[i:i + window, j:j + window]
            mx, my = px.mean((0, 1)), py.mean((0, 1))
            vx, vy = px.var((0, 1)), py.var((0, 1))
            cov = ((px - mx) * (py - my)).mean((0, 1))
            out[i, j] = ((2 * mx * my + c1) * (2 * cov + c2)) / ((mx**2 + my**2 + c1) * (vx + vy + c2))
    return out


def _images(seed, shape=(1, 12, 16, 3)):
    rng = np.random.default_rng(seed)
    return rng.random(shape, dtype=np.float32)


def test_ssim_matches_numpy_reference():
    x = _images(0)
    y = np.clip(x + 0.2 * _images(1) - 0.1, 0, 1).astype(np.float32)
    np.testing.assert_allclose(ssim(x, y, window=5)[0], _ssim_numpy(x[0], y[0]), atol=2e-4)


def test_ssim_of_image_with_itself_is_one():
    x = _images(2)
    np.testing.assert_allclose(ssim(x, x), 1.0, atol=1e-5)


def _warp_case(seed=3, h=24, w=32):
    rng = np.random.default_rng(seed)
    src = jnp.asarray(cvsmooth(rng.random((1, h, w, 3), dtype=np.float32)))
    depth = jnp.asarray(rng.uniform(4.0, 8.0, (1, h, w, 1)).astype(np.float32))
    K = jnp.array([[[30.0, 0, (w - 1) / 2], [0, 30.0, (h - 1) / 2], [0, 0, 1]]])
    pose = jnp.array([0.01, -0.02, 0.005, 0.1, -0.05, 0.2])
    return src, depth, K, pose


def cvsmooth(img):
    """A smooth image (box-blurred noise), so that small pose errors change the warp smoothly."""
    import cv2

    return np.stack([cv2.blur(im, (5, 5)) for im in img])


def test_photometric_loss_is_zero_for_perfect_warp_and_grows_with_pose_error():
    src, depth, K, pose = _warp_case()
    target, valid = inverse_warp(src, depth, pose_vec_to_matrix(pose)[None], K)

    def loss_at(p):
        warped, v = inverse_warp(src, depth, pose_vec_to_matrix(p)[None], K)
        return float(appearance_loss(target, warped, v, jnp.ones_like(v)))

    assert float(jnp.mean(valid)) > 0.5
    assert loss_at(pose) < 1e-5
    errors = [loss_at(pose + jnp.array([0, 0, 0, d, 0, 0])) for d in (0.05, 0.2, 0.5)]
    assert 1e-3 < errors[0] < errors[1] < errors[2]


# The L1 term's reduction over colour channels: the paper's ||I_hat - I||_1 sums them,
# SfMLearner's code averages; appearance_loss's default (when it has the option) is the reference.
_L1_DEFAULT = getattr(inspect.signature(appearance_loss).parameters.get("l1"), "default", "mean")


def _appearance_numpy(t, w, valid, mask=None, alpha_s=0.85, lambda_m=0.01, l1=_L1_DEFAULT):
    """Section 4.4's L_a transcribed: valid-pixel means of M |I_hat - I| and clip((1 - SSIM) / 2)."""
    t, w, valid = (np.asarray(x, np.float64)[0] for x in (t, w, valid))
    l1 = np.abs(w - t).sum(-1, keepdims=True) if l1 == "sum" else np.abs(w - t).mean(-1, keepdims=True)
    dssim = np.clip((1 - _ssim_numpy(w, t)) / 2, 0, 1).mean(-1, keepdims=True)
    m = 1.0 if mask is None else np.asarray(mask, np.float64)[0]
    loss = (1 - alpha_s) * np.sum(m * l1 * valid) / np.sum(valid) + alpha_s * np.sum(dssim * valid) / np.sum(valid)
    if mask is not None:
        loss += lambda_m * np.mean(-np.log(m))
    return loss


def test_out_of_view_pixels_do_not_count():
    """At the paper's alpha_s = 0.85 (SSIM term on): pixels outside `valid`, and more than the
    SSIM window's reach (2 px) from it, change nothing; the loss is the valid-pixel mean."""
    t = _images(4)
    w = _images(5)
    valid = np.zeros((1, 12, 16, 1), np.float32)
    valid[:, :, :8] = 1
    w_changed = w.copy()
    w_changed[:, :, 10:] = 0.0  # invalid pixels beyond the 5x5 SSIM windows of valid ones
    a = appearance_loss(t, w, valid, alpha_s=0.85)
    b = appearance_loss(t, w_changed, valid, alpha_s=0.85)
    np.testing.assert_allclose(a, b, rtol=1e-6)
    np.testing.assert_allclose(a, _appearance_numpy(t, w, valid), rtol=1e-4)
    # Changing a valid pixel does change it (the test can fail).
    w_valid = w.copy()
    w_valid[:, 3, 3] = 1.0 - w_valid[:, 3, 3]
    assert abs(float(appearance_loss(t, w_valid, valid, alpha_s=0.85)) - float(a)) > 1e-4


def _smoothness_numpy(disp, image):
    """`mean |dx d| e^{-|dx I|} + mean |dy d| e^{-|dy I|}`, d = disp / mean(disp) per image."""
    disp, image = np.asarray(disp, np.float64), np.asarray(image, np.float64)
    out = 0.0
    b, h, w, _ = disp.shape
    sx = sy = 0.0
    for k in range(b):
        d = disp[k, ..., 0] / disp[k].mean()
        for i in range(h):
            for j in range(w):
                if j + 1 < w:
                    sx += abs(d[i, j + 1] - d[i, j]) * np.exp(-np.mean(np.abs(image[k, i, j + 1] - image[k, i, j])))
                if i + 1 < h:
                    sy += abs(d[i + 1, j] - d[i, j]) * np.exp(-np.mean(np.abs(image[k, i + 1, j] - image[k, i, j])))
    out = sx / (b * h * (w - 1)) + sy / (b * (h - 1) * w)
    return out


def test_smoothness_matches_numpy_transcription():
    rng = np.random.default_rng(11)
    disp = rng.uniform(0.2, 2.0, (2, 6, 9, 1)).astype(np.float32)
    image = rng.random((2, 6, 9, 3)).astype(np.float32)
    np.testing.assert_allclose(edge_aware_smoothness(disp, image), _smoothness_numpy(disp, image), rtol=1e-5)
    # Normalised by the mean disparity: scaling the disparity changes nothing.
    np.testing.assert_allclose(edge_aware_smoothness(3.0 * disp, image), _smoothness_numpy(disp, image), rtol=1e-5)


CFG_L1 = getattr(LossConfig(), "l1", "mean")


def test_multi_scale_total_matches_hand_sum():
    """`L = lambda_a mean_s L_a(s) + lambda_r mean_s L_r(s) / 2^s` over two scales, with a mask."""
    rng = np.random.default_rng(12)
    scales, app, smooth = [], [], []
    for s, (h, w) in enumerate([(12, 16), (6, 8)]):
        t, wp = rng.random((1, h, w, 3)).astype(np.float32), rng.random((1, h, w, 3)).astype(np.float32)
        valid = (rng.random((1, h, w, 1)) > 0.3).astype(np.float32)
        mask = rng.uniform(0.3, 1.0, (1, h, w, 1)).astype(np.float32)
        disp = rng.uniform(0.5, 1.5, (1, h, w, 1)).astype(np.float32)
        scales.append(ScaleTerms(t, wp, valid, mask, disp))
        app.append(_appearance_numpy(t, wp, valid, mask, alpha_s=0.85, lambda_m=0.01, l1=CFG_L1))
        smooth.append(_smoothness_numpy(disp, t) / 2**s)
    cfg = LossConfig(alpha_s=0.85, lambda_a=1.3, lambda_r=0.5, lambda_m=0.01, use_mask=True)
    total, terms = self_supervised_loss(scales, cfg)
    np.testing.assert_allclose(terms["appearance"], np.mean(app), rtol=1e-4)
    np.testing.assert_allclose(terms["smoothness"], np.mean(smooth), rtol=1e-4)
    np.testing.assert_allclose(total, 1.3 * np.mean(app) + 0.5 * np.mean(smooth), rtol=1e-4)
    # Without MaskNet the mask is ignored (no weighting, no regulariser).
    no_mask, _ = self_supervised_loss(scales, dataclasses.replace(cfg, use_mask=False))
    app_nm = [_appearance_numpy(t.target, t.warped, t.valid, l1=CFG_L1) for t in scales]
    np.testing.assert_allclose(no_mask, 1.3 * np.mean(app_nm) + 0.5 * np.mean(smooth), rtol=1e-4)


def test_mask_regulariser_is_cross_entropy_towards_one():
    np.testing.assert_allclose(mask_regulariser(jnp.ones((1, 4, 4, 1))), 0.0, atol=1e-6)
    np.testing.assert_allclose(mask_regulariser(jnp.full((1, 4, 4, 1), 0.5)), np.log(2.0), rtol=1e-5)


def test_mask_weights_l1_and_is_regularised():
    t, w = _images(6), _images(7)
    valid = np.ones((1, 12, 16, 1), np.float32)
    m = jnp.full((1, 12, 16, 1), 0.25)
    full = appearance_loss(t, w, valid, jnp.ones_like(m), alpha_s=0.0, lambda_m=0.01)
    quarter = appearance_loss(t, w, valid, m, alpha_s=0.0, lambda_m=0.01)
    np.testing.assert_allclose(quarter, 0.25 * full + 0.01 * np.log(4.0), rtol=1e-5)


def test_smoothness_zero_for_constant_disparity_and_edge_aware():
    img = _images(8)
    np.testing.assert_allclose(edge_aware_smoothness(jnp.full((1, 12, 16, 1), 0.3), img), 0.0, atol=1e-7)
    # A disparity step where the image has an edge costs less than the same step on flat image.
    disp = np.ones((1, 12, 16, 1), np.float32)
    disp[:, :, 8:] = 2.0
    flat = np.full((1, 12, 16, 3), 0.5, np.float32)
    edge = flat.copy()
    edge[:, :, 8:] = 1.0
    assert float(edge_aware_smoothness(disp, edge)) < float(edge_aware_smoothness(disp, flat))


class LossVariantsTest(chex.TestCase):
    @chex.variants(with_jit=True, without_jit=True)
    def test_gradients_finite_at_perfect_warp(self):
        src, depth, K, pose = _warp_case()
        target, _ = inverse_warp(src, depth, pose_vec_to_matrix(pose)[None], K)

        def loss(p):
            warped, v = inverse_warp(src, depth, pose_vec_to_matrix(p)[None], K)
            return appearance_loss(target, warped, v, jnp.full_like(v, 0.9))

        g = self.variant(jax.grad(loss))(pose)
        assert np.all(np.isfinite(g))


def test_photometric_gradient_matches_central_finite_differences():
    """d L_a / d pose through the warp, float64, at a pose off the perfect warp (where |.| has its
    kink at every pixel), with the step checked not to cross a pixel-grid line, flip the sign of
    a residual, move the validity mask or the (1 - SSIM) / 2 clip."""
    with enable_x64():
        src, depth, K, pose = (jnp.asarray(x, jnp.float64) for x in _warp_case())
        target, _ = inverse_warp(src, depth, pose_vec_to_matrix(pose)[None], K)
        mask = jnp.asarray(np.random.default_rng(9).uniform(0.5, 1.0, depth.shape))
        p0 = pose + jnp.array([0.004, -0.003, 0.002, 0.03, 0.02, -0.04])

        def parts(p):
            warped, v = inverse_warp(src, depth, pose_vec_to_matrix(p)[None], K)
            loss = appearance_loss(target, warped, v, mask, alpha_s=0.85)
            s = (1.0 - ssim(warped, target)) / 2.0
            return loss, (jnp.sign(warped - target), v, (s > 0) & (s < 1))

        f = jax.jit(lambda p: parts(p)[0])
        kinks = jax.jit(lambda p: parts(p)[1])
        g = jax.grad(f)(p0)
        eps = 1e-7
        k0 = kinks(p0)
        for i in range(6):
            e = eps * jnp.eye(6)[i]
            for k in (kinks(p0 + e), kinks(p0 - e)):
                for a, b in zip(k, k0):
                    np.testing.assert_array_equal(a, b)
            fd = (float(f(p0 + e)) - float(f(p0 - e))) / (2 * eps)
            np.testing.assert_allclose(float(g[i]), fd, rtol=1e-5, atol=1e-7)
        assert float(jnp.abs(g).max()) > 1e-2
