"""Depth prediction with a pretrained model: the DepthNet run over images, outside any training.

The DepthNet takes windows of `N = cfg.model.window_len` frames with a ConvLSTM in its encoder
(section 4.2), so how images are grouped into windows matters. A **sequence** (a directory of
frames, in natural name order) is fed so that every frame is predicted with the real frames
before it as the ConvLSTM's history, the way the model was trained (`cfg.meta.lstm_state`):

- `"stream"` (the carry flows from window to window; also models whose config predates the
  field): consecutive, non-overlapping windows `[0, N)`, `[N, 2N)`, ...; the ConvLSTM state after
  each window's last frame starts the next, so frame t has seen frames `0..t`;
- `"window"` (every window starts from a zero state): sliding windows; the first window
  `[0, N)` gives frames `0..N-1`, then each frame t is the newest frame of `[t - N + 1, t]`, so it
  has seen the N - 1 frames before it, like the newest frame of a training window.

A window that the sequence cannot fill (fewer than N frames) is filled by repeating its last
frame; the repeats are discarded. So a **single image** is one window of N copies of the image
from a zero ConvLSTM state (the start of a stream), and its depth is the first copy's.

The network runs at its own resolution (`cfg.model.height` x `width`) with plain LayerNorm
(`beta = 1.0`) from the source statistics `F_s`, as a frozen model (no online adaptation).
Disparity is resized back to each image's size (bilinear) and depth is `1 / disparity`, in the
model's units: a monocular model's depth is only known up to scale (evaluate it with median
scaling).
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

import chex
import cv2
import jax
import numpy as np

from jaxvo.data import image_io
from jaxvo.data.folder import _natural_key  # the frame order of `open_folder`
from jaxvo.data.windows import resize_image
from jaxvo.meta.task import StreamState, initial_state
from jaxvo.nets import model


def list_images(spec: str | os.PathLike) -> list[Path]:
    """The image files of `spec`: itself for a file, a directory's images in natural name order.

    Raises:
        FileNotFoundError: no such file or directory.
        ValueError: a directory without images, or two images sharing a name stem.
    """
    p = Path(spec)
    if p.is_file():
        return [p]
    if not p.is_dir():
        raise FileNotFoundError(2, "no such image file or directory", str(p))
    files = sorted((f for f in p.iterdir() if f.is_file() and f.suffix.lower() in image_io.IMAGE_SUFFIXES), key=_natural_key)
    if not files:
        raise ValueError(f"{p}: no images ({', '.join(image_io.IMAGE_SUFFIXES)})")
    stems: dict[str, Path] = {}
    for f in files:
        if f.stem in stems:
            raise ValueError(f"{f}: same name stem as {stems[f.stem]}; the outputs would collide")
        stems[f.stem] = f
    return files


@functools.partial(jax.jit, static_argnames=("graphdef", "align", "downsample"))
def window_step(params, state: StreamState, frames: jax.Array, *, graphdef, align=None, downsample: int = 1):
    """One window, frozen (`beta = 1.0`); returns the state after its last frame.

    Args:
        params: network parameters.
        state: stream state before the window (`initial_state(F_s)` at the start).
        frames: `(1, N, h, w, 3)` in [0, 1] at the model's resolution.
        graphdef: network structure (static).
        align: `cfg.meta.align` where the config has it (static), else None.
        downsample: `cfg.model.input_downsample` (static).

    Returns:
        `(disp, state)`: `(N, h, w)` finest-scale disparity and the state after frame N - 1.
    """
    chex.assert_rank(frames, 5)
    n = frames.shape[1]
    kw = {} if align is None else {"align": align}
    out, stats, carry = model.apply(graphdef, params, state.stats, frames, state.carry,
                                    beta=1.0, carry_index=n - 1, downsample=downsample, **kw)
    return out["disp"][0][0, ..., 0], StreamState(stats, carry)


def predict_disparity(pre, images: Iterable[np.ndarray]) -> Iterator[np.ndarray]:
    """Disparity of every image of a stream, in order, at the model's resolution.

    Args:
        pre: a `jaxvo.model_io.Pretrained` (or anything with `cfg`, `graphdef`,
            `params`, `source_stats`).
        images: `(H, W, 3)` uint8 RGB frames of one stream, in order (any size; each is resized
            to the model's). How they are grouped into windows: the module docstring.

    Yields:
        `(h, w)` float32 disparity (1 / depth in the model's units) of each image.
    """
    cfg = pre.cfg
    n, size = cfg.model.window_len, (cfg.model.height, cfg.model.width)
    sliding = getattr(cfg.meta, "lstm_state", "stream") == "window"
    align = getattr(cfg.meta, "align", None)
    start = initial_state(pre.source_stats, cfg, 1)
    state = start

    def run(frames: list[np.ndarray]) -> np.ndarray:
        nonlocal state
        frames = frames + [frames[-1]] * (n - len(frames))  # fill a partial window with repeats
        disp, after = window_step(pre.params, state if not sliding else start, np.stack(frames)[None],
                                  graphdef=pre.graphdef, align=align, downsample=cfg.model.input_downsample)
        state = after
        disp = np.asarray(disp)
        if not np.isfinite(disp).all():
            raise ValueError("the model predicted non-finite disparity; are its weights finite?")
        return disp

    window: list[np.ndarray] = []
    started = False  # the first full window has been run
    for img in images:
        window.append(resize_image(img, size))
        if len(window) < n:
            continue
        if sliding and started:
            yield run(window)[-1]
        else:
            yield from run(window)
        started = True
        window = window[1:] if sliding else []
    if window and not (sliding and started):
        yield from run(window)[: len(window)]


def colorize(disp: np.ndarray) -> np.ndarray:
    """`(H, W)` disparity -> `(H, W, 3)` uint8 RGB, magma over [min, 95th percentile] (monodepth2's
    test_simple)."""
    lo, hi = float(np.min(disp)), float(np.percentile(disp, 95))
    norm = np.clip((disp - lo) / max(hi - lo, 1e-12), 0.0, 1.0)
    bgr = cv2.applyColorMap(np.round(norm * 255).astype(np.uint8), cv2.COLORMAP_MAGMA)
    return bgr[..., ::-1]


def write_depth_maps(pre, files: list[Path], out_dir: str | os.PathLike) -> dict:
    """Predicts depth of `files` (one stream, in order) and writes two files per image.

    Writes `OUT/<stem>.npy`, `(H, W)` float32 depth at the image's own size (`1 / disparity`
    resized bilinearly; the model's units, up to scale), and `OUT/<stem>_disp.png`, the coloured
    disparity.

    Returns:
        a summary: `images`, `out`, `model_size`, `window`, `ms_per_frame` (compile included),
        `outputs` (the `.npy` paths).

    Raises:
        FileNotFoundError, ValueError: an image is missing or cannot be decoded (named).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sizes: list[tuple[int, int]] = []

    def images():
        for f in files:
            img = image_io.read_image(f)
            sizes.append(img.shape[:2])
            yield img

    written, t0 = [], time.perf_counter()
    for k, disp in enumerate(predict_disparity(pre, images())):
        h, w = sizes[k]
        disp = cv2.resize(disp, (w, h), interpolation=cv2.INTER_LINEAR) if disp.shape != (h, w) else disp
        stem = files[k].stem
        np.save(out / f"{stem}.npy", (1.0 / disp).astype(np.float32))
        image_io.write_image(out / f"{stem}_disp.png", colorize(disp))
        written.append(str(out / f"{stem}.npy"))
    cfg = pre.cfg
    return {"images": len(written), "out": str(out), "model_size": [cfg.model.height, cfg.model.width],
            "window_len": cfg.model.window_len, "ms_per_frame": 1000 * (time.perf_counter() - t0) / max(len(written), 1),
            "outputs": written}
