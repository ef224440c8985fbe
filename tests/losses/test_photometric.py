"""Appearance and smoothness losses against NumPy references and known answers."""

import chex
import jax
import jax.numpy as jnp
import numpy as np

from jaxvo.geometry import inverse_warp, pose_vec_to_matrix
from jaxvo.losses import appearance_loss, edge_aware_smoothness, mask_regulariser, ssim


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


def test_out_of_view_pixels_do_not_count():
    t = _images(4)
    w = _images(5)
    valid = np.zeros((1, 12, 16, 1), np.float32)
    valid[:, :, :8] = 1
    w_changed = w.copy()
    w_changed[:, :, 8:] = 0.0  # change only invalid pixels (SSIM windows reach 2 px across)
    a = appearance_loss(t, w, valid, alpha_s=0.0)
    b = appearance_loss(t, w_changed, valid, alpha_s=0.0)
    np.testing.assert_allclose(a, b, rtol=1e-6)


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
