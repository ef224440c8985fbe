"""`Sequence`: the one type every loader returns (KITTI, TUM, image folder, video).

A Sequence is cheap to create: it holds file lists, stamps, intrinsics and ground truth, and
decodes images only on `load_image(i)`. Every image is checked against `image_size` when it is
loaded (and PNG/JPEG headers when the sequence is opened), so a sequence with images of
different sizes fails with the file named rather than producing a ragged batch later.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable

import numpy as np

from jaxvo.data import image_io


def _frozen(a):
    if a is None:
        return None
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class Sequence:
    """An image sequence with its camera, stamps and (optional) ground truth.

    Attributes:
        name: sequence name ('00', 'rgbd_dataset_freiburg1_xyz', a folder or video stem).
        kind: 'kitti', 'tum', 'folder' or 'video'.
        K: `(3, 3)` float64 intrinsics (px) at the native `image_size`.
        image_size: (H, W) px of every frame.
        stamps: `(T,)` float64 frame times (s).
        gt_poses: `(T, 4, 4)` float64 `T_world_cam` of the camera whose images these are, or
            None without ground truth. KITTI: `poses/XX.txt` (cam0) re-expressed for cam2 via P2,
            so pose 0 stays I. TUM: groundtruth.txt interpolated at each rgb stamp (see tum.py).
        path: the directory or file the sequence was opened from.
        image_files: one file per frame (None for a video).
        depth_files: one depth file per frame (None entries: no depth for that frame), or None.
        depth_scale: depth PNG units per metre (256 KITTI-style extra depth, 5000 TUM).
        meta: loader-specific extras (e.g. `T_cam0_cam` for KITTI, `depth_stamps` for TUM).
        gt_format: how the ground truth is associated and scored: `"kitti"` (by frame index,
            the KITTI devkit) or `"tum"` (stamped, TUM's RPE / ATE); declared by the loader.
    """

    name: str
    kind: str
    K: np.ndarray
    image_size: tuple[int, int]
    stamps: np.ndarray
    gt_poses: np.ndarray | None
    path: Path
    image_files: tuple[Path, ...] | None = None
    depth_files: tuple[Path | None, ...] | None = None
    depth_scale: float = 0.0
    reader: Callable[[int], np.ndarray] | None = dataclasses.field(default=None, repr=False)
    meta: dict = dataclasses.field(default_factory=dict, repr=False)
    gt_format: str = "kitti"

    def __post_init__(self):
        object.__setattr__(self, "K", _frozen(np.asarray(self.K, np.float64)))
        object.__setattr__(self, "stamps", _frozen(np.asarray(self.stamps, np.float64)))
        object.__setattr__(self, "gt_poses", _frozen(self.gt_poses))
        object.__setattr__(self, "image_size", tuple(int(s) for s in self.image_size))
        if self.K.shape != (3, 3):
            raise ValueError(f"{self.path}: intrinsics must be 3x3, got {self.K.shape}")
        if self.gt_poses is not None and self.gt_poses.shape != (len(self.stamps), 4, 4):
            raise ValueError(f"{self.path}: {len(self.stamps)} frames but ground truth of shape {self.gt_poses.shape}")

    @property
    def num_frames(self) -> int:
        return len(self.stamps)

    def __len__(self) -> int:
        return self.num_frames

    @property
    def has_depth(self) -> bool:
        return self.depth_files is not None and any(f is not None for f in self.depth_files)

    def _check_index(self, i: int) -> int:
        i = int(i)
        if not 0 <= i < self.num_frames:
            raise IndexError(f"{self.name}: frame {i} out of range [0, {self.num_frames})")
        return i

    def load_image(self, i: int) -> np.ndarray:
        """Frame `i` as `(H, W, 3)` uint8 RGB; ValueError naming the file if its size differs."""
        i = self._check_index(i)
        if self.reader is not None:
            img, where = self.reader(i), f"{self.path} frame {i}"
        else:
            img, where = image_io.read_image(self.image_files[i]), str(self.image_files[i])
        if img.shape[:2] != self.image_size:
            raise ValueError(f"{where}: image is {img.shape[0]}x{img.shape[1]}, expected {self.image_size[0]}x{self.image_size[1]} like the rest of the sequence")
        return img

    def load_depth(self, i: int) -> np.ndarray:
        """Depth of frame `i` as `(H, W)` float32 z-depth (m), 0 = no depth (sky, out of range).

        Raises:
            ValueError: the sequence (or this frame) has no depth.
        """
        i = self._check_index(i)
        if self.depth_files is None or self.depth_files[i] is None:
            raise ValueError(f"{self.name}: no depth for frame {i} (stamp {self.stamps[i]:.6f})")
        d = image_io.read_depth(self.depth_files[i], self.depth_scale)
        if d.shape != self.image_size:
            raise ValueError(f"{self.depth_files[i]}: depth is {d.shape[0]}x{d.shape[1]}, expected {self.image_size[0]}x{self.image_size[1]}")
        return d


def check_sizes(files: list[Path], where: str) -> tuple[int, int]:
    """The common (H, W) of image `files` (read from headers); ValueError naming the first misfit."""
    if not files:
        raise ValueError(f"{where}: no images found")
    size = image_io.image_size(files[0])
    for f in files[1:]:
        s = image_io.image_size(f)
        if s != size:
            raise ValueError(f"{f}: image is {s[0]}x{s[1]}, expected {size[0]}x{size[1]} like {files[0].name} (images of one sequence must share a size)")
    return size
