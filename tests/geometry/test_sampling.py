"""Bilinear sampling against OpenCV's remap."""

import chex
import cv2
import jax
import jax.numpy as jnp
import numpy as np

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


class SamplingVariantsTest(chex.TestCase):
    @chex.variants(with_jit=True, without_jit=True)
    def test_gradients_finite_and_jit_agrees(self):
        image, coords = _random_case(2)
        f = lambda img, c: jnp.sum(sampling.bilinear_sample(img, c)[0] ** 2)
        g_img, g_c = self.variant(jax.grad(f, argnums=(0, 1)))(image[None], coords[None])
        assert np.all(np.isfinite(g_img)) and np.all(np.isfinite(g_c))
        np.testing.assert_allclose(
            self.variant(sampling.bilinear_sample)(image[None], coords[None])[0],
            sampling.bilinear_sample(image[None], coords[None])[0], atol=1e-6)
