"""Pretraining augmentation (issue 12), NumPy on the host, seeded per batch so runs resume exactly.

Every transform acts on a whole window at once, the same for all its frames, because the loss
compares the frames with one another:

- **photometric jitter** (monodepth2's): brightness, contrast and saturation each scaled by a
  factor drawn from `[1 - s, 1 + s]`, applied with probability 0.5 per window;
- **horizontal flip**: the images mirrored and the principal point with them,
  `c_x -> (W - 1) - c_x` (pixel centres at integers), a mirrored but valid world;
- **time reversal**: the frame order reversed, a camera driving backwards through the same scene;
- **random scale-crop** (SfMLearner's): the frames enlarged by a factor drawn from `[1, 1 + s]`
  and cropped back to `(H, W)` at a random offset, the intrinsics with them (focal lengths
  times the factor, principal point moved with the pixel centres and the offset): a camera
  with a longer lens and another principal point, seeing the same motion;
- **camera effects** (the target looks' post effects, `jaxvo/data/synth/shade.py`), applied
  with probability 0.5 per window after the crop, as a sensor would: a white balance (each
  channel's gain drawn from `[1 - s_c, 1 + s_c]`, the same for the window), an exposure that
  drifts from frame to frame (a log-exposure random walk with per-frame std `s_d`, starting at
  0 on the window's first frame: it breaks brightness constancy, as dusk's auto-exposure does)
  and Gaussian pixel noise of a sigma drawn from `[0, s_n]`.

All are off by default (`train.aug_*`) and in every preset.
"""

from __future__ import annotations

import cv2
import numpy as np

_LUMA = np.array([0.299, 0.587, 0.114], np.float32)


def jitter(images: np.ndarray, brightness: float, contrast: float, saturation: float) -> np.ndarray:
    """`(..., H, W, 3)` frames of one window in [0, 1], scaled around their grey levels, clipped."""
    x = images * brightness
    mean = np.mean(x @ _LUMA)  # the window's mean grey level
    x = (x - mean) * contrast + mean
    grey = (x @ _LUMA)[..., None]
    x = (x - grey) * saturation + grey
    return np.clip(x, 0.0, 1.0).astype(images.dtype)


def camera(images: np.ndarray, gains: np.ndarray, log_exposure: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """`(N, H, W, 3)` frames of one window in [0, 1] through a camera's post effects, clipped.

    Args:
        images: the window's frames.
        gains: `(3,)` per-channel white balance.
        log_exposure: `(N,)` each frame's log gain.
        noise: `(N, H, W, 3)` additive pixel noise (zeros: none).
    """
    x = images * gains * np.exp(log_exposure)[:, None, None, None] + noise
    return np.clip(x, 0.0, 1.0).astype(images.dtype)


def flip(images: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mirrors `(N, H, W, 3)` frames left-right; `K` `(3, 3)` follows (`c_x -> W - 1 - c_x`)."""
    K = K.copy()
    K[0, 2] = images.shape[-2] - 1 - K[0, 2]
    return images[..., ::-1, :].copy(), K


def scale_crop(images: np.ndarray, K: np.ndarray, scale: float, offset: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Enlarges `(N, H, W, 3)` frames by `scale` >= 1 and crops `(H, W)` back out; `K` follows.

    The enlarged size is `(round(H scale), round(W scale))`, so each axis has its own exact factor
    `s = size' / size`; `cv2.resize` maps pixel centres as `u' = s (u + 1/2) - 1/2`, so
    `f' = s f` and `c' = s (c + 1/2) - 1/2 - o`, with the crop's offset `o` in whole pixels.

    Args:
        images: one window's frames.
        K: `(3, 3)` its intrinsics.
        scale: the enlargement.
        offset: `(oy, ox)` in [0, 1]: where the crop starts, as a fraction of the slack.
    """
    n, h, w, c = images.shape
    hs, ws = max(h, round(h * scale)), max(w, round(w * scale))
    oy, ox = round(offset[0] * (hs - h)), round(offset[1] * (ws - w))
    sy, sx = hs / h, ws / w
    big = [cv2.resize(f, (ws, hs), interpolation=cv2.INTER_LINEAR) for f in images]
    out = np.stack([f[oy:oy + h, ox:ox + w] for f in big]).reshape(n, h, w, c).astype(images.dtype)
    K = K.copy()
    K[0, 0], K[1, 1] = K[0, 0] * sx, K[1, 1] * sy
    K[0, 2] = sx * (K[0, 2] + 0.5) - 0.5 - ox
    K[1, 2] = sy * (K[1, 2] + 0.5) - 0.5 - oy
    return out, K


def augment_batch(batch: dict, rng: np.random.Generator, *, jitter_strength: float = 0.0, flip_prob: float = 0.0,
                  reverse_prob: float = 0.0, crop_scale: float = 0.0, colour: float = 0.0, drift: float = 0.0,
                  noise: float = 0.0) -> dict:
    """One batch `{images (B, N, H, W, 3), K (B, 3, 3), ...}` with each window transformed.

    Args:
        batch: from `random_windows`.
        rng: this batch's generator.
        jitter_strength: s of the jitter factors `[1 - s, 1 + s]` (monodepth2: 0.2; 0: off).
        flip_prob: probability of a horizontal flip per window.
        reverse_prob: probability of reversing a window's frame order.
        crop_scale: s of the scale-crop's factor `[1, 1 + s]` (SfMLearner: 0.15; 0: off).
        colour: s_c of the white balance's channel gains `[1 - s_c, 1 + s_c]` (0: off).
        drift: s_d, the per-frame std of the log-exposure random walk (town_dusk: 0.01; 0: off).
        noise: s_n, the largest pixel-noise sigma (town_dusk: 3/255; 0: off).
    """
    images, K = batch["images"].copy(), batch["K"].copy()
    indices = batch["indices"].copy() if "indices" in batch else None
    for b in range(images.shape[0]):
        # Draw every number whatever the switches, so one switch does not reorder another's draws.
        do_jitter, factors = rng.random() < 0.5, rng.uniform(1 - jitter_strength, 1 + jitter_strength, 3)
        do_flip, do_reverse = rng.random() < flip_prob, rng.random() < reverse_prob
        if jitter_strength > 0 and do_jitter:
            images[b] = jitter(images[b], *factors)
        if do_flip:
            images[b], K[b] = flip(images[b], K[b])
        if do_reverse:
            images[b] = images[b, ::-1]
            if indices is not None:
                indices[b] = indices[b, ::-1]
    # Drawn after the other transforms' numbers, so that turning the crop on leaves them as they were.
    crops = rng.uniform(size=(images.shape[0], 3))
    if crop_scale > 0:
        for b, (u_scale, oy, ox) in enumerate(crops):
            images[b], K[b] = scale_crop(images[b], K[b], 1.0 + crop_scale * u_scale, (oy, ox))
    # The camera effects' numbers come last, for the same reason, all of them whichever effect is on.
    if colour or drift or noise:
        n = images.shape[1]
        for b in range(images.shape[0]):
            do_camera, gains = rng.random() < 0.5, rng.uniform(1 - colour, 1 + colour, 3)
            steps, sigma = rng.normal(0.0, 1.0, n - 1) * drift, rng.uniform(0.0, noise)
            pixel_noise = rng.normal(0.0, 1.0, images[b].shape).astype(np.float32) * sigma
            if do_camera:
                images[b] = camera(images[b], gains.astype(np.float32),
                                   np.concatenate([[0.0], np.cumsum(steps)]).astype(np.float32), pixel_noise)
    out = dict(batch, images=images, K=K)
    if indices is not None:
        out["indices"] = indices
    return out


def augmented(batches, *, seed: int, start: int, jitter_strength: float, flip_prob: float, reverse_prob: float,
              crop_scale: float = 0.0, colour: float = 0.0, drift: float = 0.0, noise: float = 0.0):
    """Augments an iterator of batches; batch j (counting from 0 at step 0) draws from
    `default_rng([seed, 0xA6, start + j])`, so a resumed run sees the same augmentation."""
    if not (jitter_strength or flip_prob or reverse_prob or crop_scale or colour or drift or noise):
        yield from batches
        return
    for j, batch in enumerate(batches, start=start):
        yield augment_batch(batch, np.random.default_rng([seed, 0xA6, j]), jitter_strength=jitter_strength,
                            flip_prob=flip_prob, reverse_prob=reverse_prob, crop_scale=crop_scale,
                            colour=colour, drift=drift, noise=noise)
