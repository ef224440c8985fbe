"""Inverse warping with known answers (Eq. 1)."""

import chex
import jax
import jax.numpy as jnp
import numpy as np

from jaxvo.geometry import camera, intrinsics, se3, warp

H, W = 12, 20
FX, FY, CX, CY = 100.0, 90.0, 9.5, 5.5


def _K(b=1):
    K = np.array([[FX, 0, CX], [0, FY, CY], [0, 0, 1]], np.float32)
    return jnp.asarray(np.broadcast_to(K, (b, 3, 3)))


def _image(seed=0, c=3):
    return jnp.asarray(np.random.default_rng(seed).random((1, H, W, c), dtype=np.float32))


def _plane(z=10.0):
    return jnp.full((1, H, W, 1), z, jnp.float32)


def _T(vec):
    return se3.pose_vec_to_matrix(jnp.asarray(vec, jnp.float32))[None]


def test_warp_identity_pose_is_noop():
    img = _image()
    depth = jnp.asarray(np.random.default_rng(3).uniform(1, 50, (1, H, W, 1)).astype(np.float32))
    warped, valid = warp.inverse_warp(img, depth, jnp.eye(4)[None], _K())
    np.testing.assert_allclose(warped, img, atol=1e-4)
    assert float(valid.min()) == 1.0


def test_sideways_translation_gives_analytic_pixel_shift():
    # Fronto-parallel plane at Z; the source camera sits t_x to the left of the target... p_src =
    # p_tgt + t, so u_src = u_tgt + fx * t_x / Z: here exactly 2 px.
    z, tx = 10.0, 0.2
    img = _image(1)
    warped, valid = warp.inverse_warp(img, _plane(z), _T([0, 0, 0, tx, 0, 0]), _K())
    shift = int(round(FX * tx / z))
    np.testing.assert_allclose(warped[0, :, : W - shift], img[0, :, shift:], atol=1e-4)
    np.testing.assert_array_equal(valid[0, :, : W - shift, 0], 1.0)
    np.testing.assert_array_equal(valid[0, :, W - shift :, 0], 0.0)


def test_forward_translation_scales_about_principal_point():
    z, tz = 10.0, 2.0
    coords, in_front = warp.source_coords(_plane(z), _T([0, 0, 0, 0, 0, tz]), _K())
    grid = camera.pixel_grid(H, W)
    expected_u = (grid[..., 0] - CX) * z / (z + tz) + CX
    expected_v = (grid[..., 1] - CY) * z / (z + tz) + CY
    np.testing.assert_allclose(coords[0, ..., 0], expected_u, atol=1e-4)
    np.testing.assert_allclose(coords[0, ..., 1], expected_v, atol=1e-4)
    assert bool(jnp.all(in_front))


def test_points_behind_source_camera_are_invalid():
    _, valid = warp.inverse_warp(_image(), _plane(5.0), _T([0, 0, 0, 0, 0, -6.0]), _K())
    assert float(valid.max()) == 0.0


def test_backproject_then_project_is_identity():
    depth = jnp.asarray(np.random.default_rng(0).uniform(1, 80, (2, H, W, 1)).astype(np.float32))
    coords, _ = camera.project(camera.backproject(depth, _K(2)), _K(2))
    np.testing.assert_allclose(coords, np.broadcast_to(camera.pixel_grid(H, W)[..., :2], coords.shape), atol=1e-3)


def test_scaled_intrinsics_follow_cv2_resize_pixel_centres():
    K = np.array([[FX, 0, CX], [0, FY, CY], [0, 0, 1]])
    K2 = intrinsics.scale_intrinsics(K, 0.5, 0.25)
    # A point at the principal point of the original image sits at (cx + 0.5) * s - 0.5.
    np.testing.assert_allclose(K2, [[50, 0, 4.5], [0, 22.5, 1.0], [0, 0, 1]])
    np.testing.assert_allclose(intrinsics.scale_intrinsics(jnp.asarray(K), 2.0, 2.0)[0, 2], 2 * CX + 0.5)


class WarpVariantsTest(chex.TestCase):
    @chex.variants(with_jit=True, without_jit=True)
    def test_jit_and_eager_agree(self):
        args = (_image(2), _plane(7.0), _T([0.01, -0.02, 0.03, 0.1, 0.05, 0.3]), _K())
        out = self.variant(warp.inverse_warp)(*args)
        ref = warp.inverse_warp(*args)
        np.testing.assert_allclose(out[0], ref[0], atol=1e-5)
        np.testing.assert_array_equal(out[1], ref[1])

    @chex.variants(with_jit=True, without_jit=True)
    def test_gradients_finite_at_zero_motion(self):
        src, tgt = _image(4), _image(5)
        depth = _plane(8.0)

        def loss(vec):
            warped, valid = warp.inverse_warp(src, depth, se3.pose_vec_to_matrix(vec)[None], _K())
            return jnp.sum(valid * jnp.abs(warped - tgt)) / (jnp.sum(valid) + 1.0)

        g = self.variant(jax.grad(loss))(jnp.zeros(6))
        hvp = self.variant(lambda v: jax.jvp(jax.grad(loss), (jnp.zeros(6),), (v,))[1])(jnp.ones(6))
        assert np.all(np.isfinite(g)) and np.all(np.isfinite(hvp))
        assert float(jnp.abs(g).sum()) > 0.0
