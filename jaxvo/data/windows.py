"""Windows of frames at the model's resolution: streams for online adaptation, seeded random
batches for pretraining.

A window is a dict of NumPy arrays:
    `images` `(N, h, w, 3)` float32 in [0, 1], resized with `cv2.resize` (INTER_AREA when
    shrinking, INTER_LINEAR when enlarging);
    `K` `(3, 3)` float32, the native intrinsics scaled to `(h, w)` (pixel centres kept);
    `indices` `(N,)` int64 frame indices in the sequence.
Batches stack a leading B axis (and add `seq` `(B,)`, the index of each window's sequence).
Window frames are `start + step * arange(N)`; consecutive stream windows start `stride` apart,
so `D_i` and `D_{i+1}` overlap by `N - stride // step` frames when `stride < N * step`.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Iterable, Iterator, Sequence as Seq

import cv2
import numpy as np

from jaxvo.data.sequence import Sequence
from jaxvo.data.camera import scale_intrinsics


def resize_image(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """`(H, W, 3)` uint8 -> `(h, w, 3)` float32 in [0, 1] at `size` = (h, w)."""
    h, w = size
    if image.shape[:2] != (h, w):
        shrink = h < image.shape[0] or w < image.shape[1]
        image = cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
    return image.astype(np.float32) * np.float32(1 / 255)


def scaled_K(K: np.ndarray, native: tuple[int, int], size: tuple[int, int]) -> np.ndarray:
    """`(3, 3)` float32 intrinsics of an image resized from `native` (H, W) to `size` (h, w)."""
    return scale_intrinsics(np.asarray(K, np.float64), size[1] / native[1], size[0] / native[0]).astype(np.float32)


def window_starts(num_frames: int, n: int, *, stride: int = 1, step: int = 1) -> np.ndarray:
    """Start frames of all complete windows of `n` frames spaced `step` apart, every `stride` frames."""
    if n < 1 or stride < 1 or step < 1:
        raise ValueError(f"window length, stride and step must be >= 1, got n={n}, stride={stride}, step={step}")
    last = num_frames - 1 - step * (n - 1)
    return np.arange(0, last + 1, stride, dtype=np.int64) if last >= 0 else np.zeros(0, np.int64)


class _Frames:
    """Resized frames of one sequence with a small LRU, so overlapping windows decode once."""

    def __init__(self, seq: Sequence, size: tuple[int, int], capacity: int):
        self.seq, self.size, self.capacity, self.cache = seq, tuple(size), capacity, OrderedDict()

    def __call__(self, i: int) -> np.ndarray:
        if i in self.cache:
            self.cache.move_to_end(i)
            return self.cache[i]
        img = resize_image(self.seq.load_image(i), self.size)
        self.cache[i] = img
        if len(self.cache) > self.capacity:
            self.cache.popitem(last=False)
        return img


def load_window(seq: Sequence, indices: Seq[int], size: tuple[int, int], frames=None) -> dict[str, np.ndarray]:
    """One window of `seq` at `size` = (h, w): a dict of `images`, `K`, `indices` (module doc)."""
    get = frames or (lambda i: resize_image(seq.load_image(i), size))
    idx = np.asarray(indices, np.int64)
    return {"images": np.stack([get(int(i)) for i in idx]), "K": scaled_K(seq.K, seq.image_size, size), "indices": idx}


def stream_windows(seq: Sequence, n: int, *, size: tuple[int, int], stride: int = 1, step: int = 1, start: int = 0) -> Iterator[dict[str, np.ndarray]]:
    """Windows of `seq` in stream order, for online adaptation.

    Args:
        seq: the sequence.
        n: frames per window (N).
        size: model resolution (h, w).
        stride: frames between consecutive window starts.
        step: frames between consecutive frames of a window.
        start: first frame of the first window.

    Yields:
        window dicts `D_0, D_1, ...` (module doc).
    """
    frames = _Frames(seq, size, capacity=n + 2)
    for s in window_starts(seq.num_frames - start, n, stride=stride, step=step) + start:
        yield load_window(seq, s + step * np.arange(n), size, frames)


def consecutive_pairs(windows: Iterable[dict]) -> Iterator[tuple[dict, dict]]:
    """`(D_i, D_{i+1})` for consecutive items of `windows` (the meta-objective's task pairs)."""
    prev = None
    for w in windows:
        if prev is not None:
            yield prev, w
        prev = w


def stack(items: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Stacks window dicts along a new leading B axis."""
    return {k: np.stack([it[k] for it in items]) for k in items[0]}


def random_windows(
    seqs: Seq[Sequence], n: int, *, size: tuple[int, int], batch_size: int, seed: int = 0, step: int = 1, stride: int = 1, skip_batches: int = 0, epochs: int | None = None
) -> Iterator[dict[str, np.ndarray]]:
    """Seeded random batches of windows across several sequences, for pretraining.

    Each epoch shuffles every (sequence, start) pair with `default_rng([seed, epoch])` and cuts
    the order into batches (the incomplete last batch is dropped). The order depends only on
    `seed` and the sequence lengths, so a run can resume with `skip_batches`.

    Args:
        seqs: the sequences (their native sizes and intrinsics may differ).
        n: frames per window.
        size: model resolution (h, w).
        batch_size: windows per batch (B).
        seed: order seed.
        step: frames between consecutive frames of a window.
        stride: spacing of candidate window starts.
        skip_batches: batches to skip from the beginning (resuming).
        epochs: number of passes, None for endless.

    Yields:
        batches `{images (B, N, h, w, 3), K (B, 3, 3), indices (B, N), seq (B,)}`.
    """
    pool = np.concatenate([np.stack([np.full(len(s), k), s], 1) for k, sq in enumerate(seqs) if len(s := window_starts(sq.num_frames, n, stride=stride, step=step))] or [np.zeros((0, 2), np.int64)])
    if len(pool) < batch_size:
        raise ValueError(f"{len(pool)} windows of {n} frames (step {step}) in {len(seqs)} sequence(s), fewer than batch_size={batch_size}")
    per_epoch = len(pool) // batch_size
    epoch, b = divmod(skip_batches, per_epoch)
    while epochs is None or epoch < epochs:
        order = pool[np.random.default_rng([seed, epoch]).permutation(len(pool))]
        for j in range(b, per_epoch):
            chosen = order[j * batch_size : (j + 1) * batch_size]
            items = [load_window(seqs[k], s + step * np.arange(n), size) for k, s in chosen]
            batch = stack(items)
            batch["seq"] = chosen[:, 0].astype(np.int64)
            yield batch
        epoch, b = epoch + 1, 0
