"""A user's own camera: a folder of images or a video file, with intrinsics given explicitly.

Images in a folder are ordered by natural sort of their names (`img2.png` before `img10.png`).
Intrinsics come from the `intrinsics` argument, else from `intrinsics.txt` or `camera.txt` in
the folder (next to the video for a video); without any the open fails, since a wrong K
silently ruins the geometry. Stamps are `i / fps` unless the video reports its own times.
"""

from __future__ import annotations

import os
import re
import threading
from pathlib import Path

import cv2
import numpy as np

from jaxvo.data import camera
from jaxvo.data.image_io import IMAGE_SUFFIXES
from jaxvo.data.sequence import Sequence, check_sizes

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg")


def _natural_key(p: Path):
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", p.name)]


def _intrinsics(intrinsics, where: Path, what: str) -> np.ndarray:
    if intrinsics is not None:
        return camera.parse_intrinsics(intrinsics)
    for name in ("intrinsics.txt", "camera.txt"):
        if (where / name).is_file():
            return camera.read_intrinsics_file(where / name)
    raise ValueError(f"{what}: intrinsics are required; pass fx fy cx cy (or a file), or put intrinsics.txt ('fx fy cx cy') in {where}")


def open_folder(spec: str | os.PathLike, *, intrinsics=None, fps: float = 10.0) -> Sequence:
    """Opens a folder of images as a sequence.

    Args:
        spec: the directory.
        intrinsics: `(fx, fy, cx, cy)`, 3x3, or a file, at the images' native size.
        fps: frame rate for the stamps (Hz).

    Returns:
        a Sequence of kind 'folder'.
    """
    d = Path(spec)
    if not d.is_dir():
        raise FileNotFoundError(2, "no such image folder", str(d))
    files = sorted((p for p in d.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES), key=_natural_key)
    if len(files) < 2:
        raise ValueError(f"{d}: found {len(files)} images; expected at least 2 ({', '.join(IMAGE_SUFFIXES)})")
    size = check_sizes(files, str(d))
    K = _intrinsics(intrinsics, d, str(d))
    return Sequence(d.name, "folder", K, size, np.arange(len(files)) / fps, None, d, tuple(files))


class _VideoReader:
    """Random access over a video by sequential decoding; re-opens to seek backwards."""

    def __init__(self, path: Path):
        self.path, self.cap, self.next, self.lock = path, None, 0, threading.Lock()

    def _open(self):
        if self.cap is not None:
            self.cap.release()
        self.cap, self.next = cv2.VideoCapture(str(self.path)), 0
        if not self.cap.isOpened():
            raise ValueError(f"{self.path}: cannot open video")

    def __call__(self, i: int) -> np.ndarray:
        with self.lock:
            if self.cap is None or i < self.next:
                self._open()
            while self.next < i:
                if not self.cap.grab():
                    raise ValueError(f"{self.path}: video ended before frame {i}")
                self.next += 1
            ok, frame = self.cap.read()
            if not ok:
                raise ValueError(f"{self.path}: cannot decode frame {i}")
            self.next += 1
            return np.ascontiguousarray(frame[..., ::-1])

    def __getstate__(self):  # picklable: the capture is re-opened lazily
        return {"path": self.path}

    def __setstate__(self, s):
        self.__init__(s["path"])


def open_video(spec: str | os.PathLike, *, intrinsics=None, fps: float | None = None) -> Sequence:
    """Opens a video file (anything OpenCV's FFmpeg backend reads) as a sequence.

    Frames are counted by decoding the whole file once (container frame counts are unreliable).

    Args:
        spec: the video file.
        intrinsics: `(fx, fy, cx, cy)`, 3x3 or a file; else intrinsics.txt next to the video.
        fps: frame rate for the stamps; default the container's (10 Hz if it has none).

    Returns:
        a Sequence of kind 'video'.
    """
    p = Path(spec)
    if not p.is_file():
        raise FileNotFoundError(2, "no such video file", str(p))
    cap = cv2.VideoCapture(str(p))
    if not cap.isOpened():
        raise ValueError(f"{p}: cannot open video (unsupported or corrupt); expected a video file OpenCV can decode ({', '.join(VIDEO_SUFFIXES)})")
    rate = fps or cap.get(cv2.CAP_PROP_FPS) or 10.0
    ok, first = cap.read()
    if not ok:
        cap.release()
        raise ValueError(f"{p}: cannot decode the first frame; expected a video with at least 2 frames")
    n = 1
    while cap.grab():
        n += 1
    cap.release()
    if n < 2:
        raise ValueError(f"{p}: has {n} frame; expected at least 2")
    K = _intrinsics(intrinsics, p.parent, str(p))
    return Sequence(p.stem, "video", K, first.shape[:2], np.arange(n) / rate, None, p, reader=_VideoReader(p))
