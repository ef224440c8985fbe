"""Bilinear sampling against OpenCV's remap."""

import chex
import cv2
import jax
import jax.numpy as jnp
import numpy as np
from jax import enable_x64

from jaxvo.geometry import sampling


def _remap(image, coords):
    u, v = coords[..., 0].astype(np.float32), coords[..., 1].astype(np.float32)
    return cv2.remap(image, u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def _random_case(seed, h=17, w=23, c=3, margin=3.0):
    rng = np.random.default_rng(seed)
    image = rng.random((h, w, c), dtype=np.float32)
    coords = np.stack(
        [rng.uniform(-margin, w - 1 + margin, (h, w)), rng.uniform(-margin, h - 1 + margin, (h, w))], -1
    ).astype(np.float32)
    return image, coords


def test_bilinear_matches_cv2_remap_on_its_subpixel_grid():
    # cv2.remap quantises coordinates to 1/32 px (INTER_BITS = 5); on that grid both are exact.
    for seed in range(3):
        image, coords = _random_case(seed)
        coords = np.round(coords * 32) / 32
        ours, _ = sampling.bilinear_sample(image[None], coords[None])
        np.testing.assert_allclose(ours[0], _remap(image, coords), atol=1e-5)


def test_bilinear_matches_cv2_remap_on_random_coordinates():
    image, coords = _random_case(7)
    ours, _ = sampling.bilinear_sample(image[None], coords[None])
    # Off the 1/32 grid OpenCV is off by at most the quantisation step times the local slope (<= 1).
    np.testing.assert_allclose(ours[0], _remap(image, coords), atol=1 / 32)


def test_inside_mask_marks_fully_supported_coordinates():
    image = np.ones((4, 5, 1), np.float32)
    coords = np.array([[[0.0, 0.0], [4.0, 3.0], [4.01, 1.0], [-0.01, 1.0], [2.5, 3.2]]], np.float32)
    sampled, inside = sampling.bilinear_sample(image[None], coords[None])
    np.testing.assert_array_equal(inside[0, 0, :, 0], [True, True, False, False, False])
    np.testing.assert_allclose(sampled[0, 0, :2, 0], 1.0)


def test_integer_coordinates_reproduce_pixels():
    image, _ = _random_case(1)
    h, w = image.shape[:2]
    v, u = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    ours, inside = sampling.bilinear_sample(image[None], np.stack([u, v], -1)[None].astype(np.float32))
    np.testing.assert_allclose(ours[0], image, atol=1e-6)
    assert bool(np.all(inside))


def _bilinear_numpy(image, coords):
    """Direct bilinear interpolation with zero padding, one output pixel at a time (float64)."""
    h, w, c = image.shape
    out = np.zeros(coords.shape[:2] + (c,))
    for i in range(coords.shape[0]):
        for j in range(coords.shape[1]):
            u, v = float(coords[i, j, 0]), float(coords[i, j, 1])
            u0, v0 = int(np.floor(u)), int(np.floor(v))
            for uu, vv, wt in ((u0, v0, (u0 + 1 - u) * (v0 + 1 - v)), (u0 + 1, v0, (u - u0) * (v0 + 1 - v)),
                               (u0, v0 + 1, (u0 + 1 - u) * (v - v0)), (u0 + 1, v0 + 1, (u - u0) * (v - v0))):
                if 0 <= uu < w and 0 <= vv < h:
                    out[i, j] += wt * image[vv, uu]
    return out


def _away_from_kinks(seed, h=9, w=11, c=2, lo=0.2, hi=0.8):
    """Coordinates whose fractional parts lie in [lo, hi]: no neighbour changes within 0.2 px."""
    rng = np.random.default_rng(seed)
    image = rng.random((h, w, c))
    base = np.stack([rng.integers(-1, w, (h, w)), rng.integers(-1, h, (h, w))], -1)
    coords = base + rng.uniform(lo, hi, (h, w, 2))
    return image, coords


def test_coordinate_gradient_matches_central_finite_differences():
    with enable_x64():
        image, coords = _away_from_kinks(4)
        weights = np.random.default_rng(5).standard_normal(coords.shape[:2] + (image.shape[-1],))
        f = jax.jit(lambda c: jnp.sum(weights * sampling.bilinear_sample(image[None], c[None])[0][0]))
        g = np.asarray(jax.grad(f)(jnp.asarray(coords)))
        assert np.abs(g).max() > 0.1
        eps = 1e-6  # << 0.2 px, the distance to the nearest kink (a pixel-grid line)
        fd = np.zeros_like(coords)
        for idx in np.ndindex(coords.shape):
            e = np.zeros_like(coords)
            e[idx] = eps
            fd[idx] = (float(f(jnp.asarray(coords + e))) - float(f(jnp.asarray(coords - e)))) / (2 * eps)
        np.testing.assert_allclose(g, fd, rtol=1e-7, atol=1e-8)


class SamplingVariantsTest(chex.TestCase):
    @chex.variants(with_jit=True, without_jit=True)
    def test_gradients_finite_and_values_match_a_fixed_reference(self):
        image, coords = _random_case(2)
        f = lambda img, c: jnp.sum(sampling.bilinear_sample(img, c)[0] ** 2)
        g_img, g_c = self.variant(jax.grad(f, argnums=(0, 1)))(image[None], coords[None])
        assert np.all(np.isfinite(g_img)) and np.all(np.isfinite(g_c))
        # A fixed reference for both variants (not the function compared with itself).
        np.testing.assert_allclose(self.variant(sampling.bilinear_sample)(image[None], coords[None])[0][0],
                                   _bilinear_numpy(image, coords), atol=1e-5)
