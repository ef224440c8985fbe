"""Pretraining augmentation: the flip keeps the camera model valid, reversal reverses, jitter is
one transform per window, and the draws resume exactly."""


import numpy as np
import pytest

from jaxvo import config
from jaxvo.data.augment import augment_batch, augmented, camera, flip, jitter, scale_crop


def _batch(b=3, n=4, h=6, w=10, seed=0):
    rng = np.random.default_rng(seed)
    K = np.tile(np.array([[8.0, 0, 3.3], [0, 8.0, 2.5], [0, 0, 1]], np.float32), (b, 1, 1))
    return {"images": rng.uniform(size=(b, n, h, w, 3)).astype(np.float32), "K": K,
            "indices": np.tile(np.arange(n), (b, 1)), "seq": np.zeros(b, np.int64)}


def test_flip_mirrors_the_image_and_the_camera():
    """A point X projects with K to column u; its mirror image (-X) projects with the flipped K
    to column W - 1 - u, where the flipped image holds the colour that was at u."""
    h, w = 6, 10
    img = np.arange(h * w * 3, dtype=np.float32).reshape(1, h, w, 3)
    K = np.array([[8.0, 0, 3.3], [0, 8.0, 2.5], [0, 0, 1]])
    out, K2 = flip(img, K)
    X = np.array([0.25, 0.1, 2.0])  # projects to column 8 * 0.125 + 3.3 = 4.3
    u = (K @ X)[0] / X[2]
    u_mirror = (K2 @ (X * [-1, 1, 1]))[0] / X[2]
    np.testing.assert_allclose(u_mirror, w - 1 - u)
    np.testing.assert_array_equal(out[0, :, w - 1 - 4], img[0, :, 4])
    assert K[0, 2] == 3.3  # the input is not modified


def test_reversal_reverses_frames_and_indices_and_flip_only_touches_flipped_windows():
    batch = _batch()
    out = augment_batch(batch, np.random.default_rng(0), reverse_prob=1.0)
    np.testing.assert_array_equal(out["images"], batch["images"][:, ::-1])
    np.testing.assert_array_equal(out["indices"], batch["indices"][:, ::-1])
    np.testing.assert_array_equal(out["K"], batch["K"])
    out = augment_batch(batch, np.random.default_rng(0), flip_prob=1.0)
    np.testing.assert_array_equal(out["images"], batch["images"][:, :, :, ::-1])
    np.testing.assert_allclose(out["K"][:, 0, 2], 10 - 1 - 3.3, rtol=1e-6)
    none = augment_batch(batch, np.random.default_rng(0))
    for k in batch:
        np.testing.assert_array_equal(none[k], batch[k])


def test_jitter_by_hand_and_one_transform_per_window():
    x = np.full((2, 1, 1, 3), 0.4, np.float32)
    x[1] = 0.2
    np.testing.assert_allclose(jitter(x, 1.0, 1.0, 1.0), x)
    np.testing.assert_allclose(jitter(x, 1.5, 1.0, 1.0), 1.5 * x, rtol=1e-6)  # grey pixels: brightness only
    # contrast 2 around the window's mean grey 0.3 (not per frame): 0.4 -> 0.5, 0.2 -> 0.1
    np.testing.assert_allclose(jitter(x, 1.0, 2.0, 1.0)[:, 0, 0, 0], [0.5, 0.1], rtol=1e-6)
    colour = np.array([[[[0.8, 0.2, 0.2]]]], np.float32)
    grey = colour @ np.array([0.299, 0.587, 0.114], np.float32)
    np.testing.assert_allclose(jitter(colour, 1.0, 1.0, 0.0), np.repeat(grey[..., None], 3, -1), rtol=1e-6)
    assert jitter(np.ones((1, 1, 1, 3), np.float32), 1.5, 1.0, 1.0).max() == 1.0  # clipped


def test_scale_crop_moves_the_camera_with_the_pixels():
    """An image that is a linear function of the normalised ray `((u - c_x) / f_x, (v - c_y) / f_y)`
    stays that function of the ray under the cropped camera `K'`: the crop and its intrinsics
    describe the same camera looking the same way."""
    h, w = 40, 60
    K = np.array([[50.0, 0, 28.7], [0, 48.0, 21.2], [0, 0, 1]])

    def render(K_, h_, w_):
        v, u = np.meshgrid(np.arange(h_, dtype=np.float64), np.arange(w_, dtype=np.float64), indexing="ij")
        x, y = (u - K_[0, 2]) / K_[0, 0], (v - K_[1, 2]) / K_[1, 1]
        g = 0.5 + 0.3 * x - 0.3 * y  # linear: bilinear resampling is exact
        return np.repeat(g[None, ..., None], 3, -1).astype(np.float32)

    img = np.concatenate([render(K, h, w)] * 2)  # a window of two frames
    out, K2 = scale_crop(img, K, 1.15, (0.3, 0.8))
    assert out.shape == img.shape and out.dtype == img.dtype
    np.testing.assert_allclose(K2[0, 0], 50.0 * round(w * 1.15) / w)
    expected = render(K2, h, w)
    np.testing.assert_allclose(out[:, 1:-1, 1:-1], np.concatenate([expected] * 2)[:, 1:-1, 1:-1], atol=2e-5)
    same, K_same = scale_crop(img, K, 1.0, (0.5, 0.5))
    np.testing.assert_allclose(same, img, atol=1e-6)
    np.testing.assert_allclose(K_same, K)


def test_crop_leaves_the_other_transforms_draws_alone():
    batch = _batch(b=6)
    plain = augment_batch(batch, np.random.default_rng(5), reverse_prob=0.5)
    cropped = augment_batch(batch, np.random.default_rng(5), reverse_prob=0.5, crop_scale=0.2)
    np.testing.assert_array_equal(plain["indices"], cropped["indices"])
    assert not np.allclose(plain["K"], cropped["K"])
    assert np.all(cropped["K"][:, 0, 0] >= batch["K"][:, 0, 0])


def test_camera_effects_by_hand():
    x = np.full((3, 1, 2, 3), 0.5, np.float32)
    gains = np.array([1.2, 1.0, 0.8], np.float32)
    log_e = np.log(np.array([1.0, 0.5, 1.5], np.float32))
    noise = np.zeros_like(x)
    noise[2, 0, 1, 0] = 0.1
    out = camera(x, gains, log_e, noise)
    np.testing.assert_allclose(out[0, 0, 0], [0.6, 0.5, 0.4], rtol=1e-6)  # white balance only
    np.testing.assert_allclose(out[1, 0, 0], [0.3, 0.25, 0.2], rtol=1e-6)  # times exp(log 0.5)
    np.testing.assert_allclose(out[2, 0, 0], [0.9, 0.75, 0.6], rtol=1e-6)
    np.testing.assert_allclose(out[2, 0, 1], [1.0, 0.75, 0.6], rtol=1e-6)  # 0.9 + 0.1, clipped at 1
    assert out.dtype == np.float32


def test_camera_effects_drift_within_a_window_and_leave_the_other_draws_alone():
    batch = _batch(b=8, n=5)
    batch["images"] = np.full_like(batch["images"], 0.5)
    plain = augment_batch(batch, np.random.default_rng(5), jitter_strength=0.3, reverse_prob=0.5, crop_scale=0.2)
    drifted = augment_batch(batch, np.random.default_rng(5), jitter_strength=0.3, reverse_prob=0.5, crop_scale=0.2,
                            drift=0.05)
    np.testing.assert_array_equal(plain["indices"], drifted["indices"])
    np.testing.assert_array_equal(plain["K"], drifted["K"])
    means = drifted["images"].mean(axis=(2, 3, 4)) / plain["images"].mean(axis=(2, 3, 4))  # (B, N) frame gains
    changed = ~np.all(np.isclose(means, 1.0), axis=1)
    assert 0 < changed.sum() < 8  # about half the windows
    np.testing.assert_allclose(means[:, 0], 1.0, rtol=1e-5)  # the walk starts at the first frame
    steps = np.diff(np.log(means[changed]), axis=1)
    assert 0.005 < np.std(steps) < 0.15
    noisy = augment_batch(batch, np.random.default_rng(1), noise=0.05)
    resid = noisy["images"] - batch["images"]
    assert 0 < np.count_nonzero(np.abs(resid).max(axis=(1, 2, 3, 4))) < 8
    assert np.abs(resid).max() < 0.5 and np.abs(resid.mean()) < 0.01  # zero-mean noise


def test_augmented_stream_resumes_exactly():
    batches = [_batch(seed=i) for i in range(6)]
    kw = dict(seed=3, jitter_strength=0.2, flip_prob=0.5, reverse_prob=0.5, crop_scale=0.15, colour=0.2, drift=0.02,
              noise=0.02)
    full = list(augmented(iter(batches), start=0, **kw))
    resumed = list(augmented(iter(batches[2:]), start=2, **kw))
    for a, b in zip(full[2:], resumed):
        np.testing.assert_array_equal(a["images"], b["images"])
        np.testing.assert_array_equal(a["K"], b["K"])
    assert any(not np.array_equal(a["images"], b["images"]) for a, b in zip(full, batches))
    off = list(augmented(iter(batches), seed=3, start=0, jitter_strength=0.0, flip_prob=0.0, reverse_prob=0.0))
    assert all(a is b for a, b in zip(off, batches))


@pytest.mark.parametrize("item, message", [
    ("train.aug_flip=1.5", "train.aug_flip=1.5: expected a probability in [0, 1]"),
    ("train.aug_jitter=-0.1", "train.aug_jitter=-0.1: expected a strength in [0, 1)"),
    ("train.aug_crop=1.5", "train.aug_crop=1.5: expected an enlargement in [0, 1]"),
    ("train.aug_colour=1.0", "train.aug_colour=1.0: expected a strength in [0, 1)"),
    ("train.aug_drift=-0.01", "train.aug_drift=-0.01: expected a per-frame log-exposure std in [0, 0.5]"),
    ("train.aug_noise=0.9", "train.aug_noise=0.9: expected a pixel-noise sigma in [0, 0.5]"),
])
def test_augmentation_settings_are_checked(item, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("(", r"\(").replace(")", r"\)")):
        config.override(config.tiny(), [item])


def test_augmentation_is_off_in_every_preset():
    for name, preset in config.PRESETS.items():
        t = preset().train
        augmentation = (t.aug_jitter, t.aug_flip, t.aug_reverse, t.aug_crop, t.aug_colour, t.aug_drift, t.aug_noise)
        assert augmentation == (0.0,) * 7, name
