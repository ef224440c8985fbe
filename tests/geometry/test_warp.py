"""Inverse warping with known answers (Eq. 1)."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
from jax import enable_x64
from scipy.spatial.transform import Rotation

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


def _warp_numpy(src, depth, vec, K):
    """Eq. 1 transcribed in float64 NumPy: p_src ~ K (R D K^-1 p + t), bilinear with zero padding.

    R from SciPy (`Rz Ry Rx`, intrinsic 'ZYX'), independent of jaxvo.geometry.se3.
    Returns `(warped, coords)` for one image `(H, W, C)`.
    """
    h, w, _ = src.shape
    R = Rotation.from_euler("ZYX", [vec[2], vec[1], vec[0]]).as_matrix()
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    rays = np.einsum("ij,hwj->hwi", np.linalg.inv(K), np.stack([u, v, np.ones_like(u)], -1))
    p = np.einsum("ij,hwj->hwi", K, np.einsum("ij,hwj->hwi", R, rays * depth) + np.asarray(vec[3:]))
    coords = p[..., :2] / p[..., 2:3]
    cu, cv = coords[..., 0], coords[..., 1]
    u0, v0 = np.floor(cu).astype(int), np.floor(cv).astype(int)
    out = np.zeros(src.shape, np.float64)
    for du, dv in ((0, 0), (1, 0), (0, 1), (1, 1)):
        uu, vv = u0 + du, v0 + dv
        wt = (1 - np.abs(cu - uu)) * (1 - np.abs(cv - vv))
        ok = (uu >= 0) & (uu < w) & (vv >= 0) & (vv < h)
        out += (wt * ok)[..., None] * src[np.clip(vv, 0, h - 1), np.clip(uu, 0, w - 1)]
    inside = (cu >= 0) & (cu <= w - 1) & (cv >= 0) & (cv <= h - 1) & (p[..., 2] > 1e-3)
    return out * inside[..., None], coords


VEC = [0.01, -0.02, 0.03, 0.1, 0.05, 0.3]


class WarpVariantsTest(chex.TestCase):
    @chex.variants(with_jit=True, without_jit=True)
    def test_matches_a_numpy_transcription(self):
        args = (_image(2), _plane(7.0), _T(VEC), _K())
        out = self.variant(warp.inverse_warp)(*args)
        ref, coords = _warp_numpy(np.asarray(args[0][0], np.float64), 7.0, VEC, np.asarray(_K()[0], np.float64))
        np.testing.assert_allclose(out[0][0], ref, atol=1e-4)
        # valid: exactly where the four neighbours lie in the image (away from the 1e-3 px band).
        clear = ((np.abs(coords[..., 0]) > 1e-2) & (np.abs(coords[..., 0] - (W - 1)) > 1e-2)
                 & (np.abs(coords[..., 1]) > 1e-2) & (np.abs(coords[..., 1] - (H - 1)) > 1e-2))
        expect = (coords[..., 0] >= 0) & (coords[..., 0] <= W - 1) & (coords[..., 1] >= 0) & (coords[..., 1] <= H - 1)
        np.testing.assert_array_equal(np.asarray(out[1][0, ..., 0])[clear], expect[clear].astype(np.float32))
        assert 0.2 < expect.mean() < 1.0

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


def test_warp_gradients_match_central_finite_differences():
    """d/d(pose, depth) of a weighted sum of the warped image, float64, at a pose whose sampling
    coordinates stay in one pixel cell (and the validity mask fixed) over the difference step."""
    with enable_x64():
        rng = np.random.default_rng(6)
        src = jnp.asarray(rng.random((1, H, W, 3)))
        depth0 = jnp.asarray(rng.uniform(6.0, 9.0, (1, H, W, 1)))
        K = jnp.asarray(np.array([[[FX, 0, CX], [0, FY, CY], [0, 0, 1]]]))
        weights = jnp.asarray(rng.standard_normal((1, H, W, 3)))
        vec0 = jnp.asarray([0.01, -0.02, 0.015, 0.13, 0.04, 0.2])

        def out(vec, depth):
            warped, valid = warp.inverse_warp(src, depth, se3.pose_vec_to_matrix(vec)[None], K)
            return jnp.sum(weights * warped), warp.source_coords(depth, se3.pose_vec_to_matrix(vec)[None], K)[0], valid

        f = jax.jit(lambda vec, depth: out(vec, depth)[0])
        probe = jax.jit(lambda vec, depth: out(vec, depth)[1:])
        g_vec, g_depth = jax.grad(f, argnums=(0, 1))(vec0, depth0)
        eps = 1e-7
        d_dir = jnp.asarray(rng.standard_normal(depth0.shape))
        cells0, valid0 = probe(vec0, depth0)
        for dvec, ddepth, analytic in [(jnp.eye(6)[i], 0.0, g_vec[i]) for i in range(6)] + [
                (jnp.zeros(6), d_dir, jnp.sum(g_depth * d_dir))]:
            for sgn in (1, -1):  # no pixel-grid kink and no validity change inside the step
                c, v = probe(vec0 + sgn * eps * dvec, depth0 + sgn * eps * ddepth)
                np.testing.assert_array_equal(np.floor(c), np.floor(cells0))
                np.testing.assert_array_equal(v, valid0)
            fd = (float(f(vec0 + eps * dvec, depth0 + eps * ddepth))
                  - float(f(vec0 - eps * dvec, depth0 - eps * ddepth))) / (2 * eps)
            np.testing.assert_allclose(float(analytic), fd, rtol=1e-5, atol=1e-6)
        assert float(jnp.abs(g_vec).max()) > 1.0


def test_inverse_intrinsics_matches_numpy_and_has_no_custom_call():
    """Closed-form K^-1 (adjugate) against `np.linalg.inv` on pinhole, skewed and general
    matrices, batched; and no LAPACK custom call in its program (jaxvo.aot loads such programs
    in processes that have not initialised LAPACK)."""
    rng = np.random.default_rng(0)
    Ks = np.stack([np.asarray(_K()[0], np.float64), [[500.0, 2.0, 320.0], [0, 480.0, 240.0], [0, 0, 1]],
                   rng.normal(size=(3, 3)) + 3 * np.eye(3)])
    with enable_x64():
        np.testing.assert_allclose(camera.inverse_intrinsics(jnp.asarray(Ks)), np.linalg.inv(Ks), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(camera.inverse_intrinsics(_K(2)), np.linalg.inv(np.asarray(_K(2))), rtol=1e-6)
    assert "custom_call" not in jax.jit(camera.inverse_intrinsics).lower(_K(2)).as_text()
