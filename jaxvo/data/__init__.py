"""Data: loaders for KITTI odometry, TUM RGB-D, image folders and videos; windows; prefetch.

NumPy/OpenCV only (no JAX). Public API:
    `open_sequence(spec, data_root=, intrinsics=, camera=)` -> `Sequence`
    `stream_windows`, `consecutive_pairs`, `random_windows`, `load_window`, `resize_image`, `scaled_K`
    `prefetch(iterable, buffer)`
    `jaxvo.data.synth`: the synthetic world (`ensure_dataset`, presets, renderer).
"""

from jaxvo.data.prefetch import Prefetcher, prefetch
from jaxvo.data.resolve import open_sequence
from jaxvo.data.sequence import Sequence
from jaxvo.data.windows import consecutive_pairs, load_window, random_windows, resize_image, scaled_K, stack, stream_windows, window_starts

__all__ = [
    "Prefetcher", "Sequence", "associate", "consecutive_pairs", "load_window", "open_sequence", "prefetch",
    "random_windows", "resize_image", "scaled_K", "stack", "stream_windows", "window_starts",
]
