"""Reading and writing images and depth maps, with errors that name the file.

Colour images are returned as `(H, W, 3)` uint8 RGB whatever the file holds (grey is
replicated, alpha dropped, 16-bit scaled down). Depth maps are 16-bit single-channel PNGs
holding `depth_m * scale` (KITTI-style extra depth: 256; TUM: 5000), 0 meaning no depth.
A file whose PNG/JPEG end marker is missing is reported as truncated rather than decoded
partially: nothing is silently skipped or silently damaged.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import cv2
import numpy as np

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".ppm", ".pgm", ".tif", ".tiff", ".webp")
_PNG_SIG = b"\x89PNG\r\n\x1a\n"
_PNG_END = b"IEND\xaeB`\x82"


def _read_bytes(path: Path) -> bytes:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "image file not found", str(path))
    data = path.read_bytes()
    if not data:
        raise ValueError(f"{path}: empty file; expected an image")
    if data.startswith(_PNG_SIG) and not data.rstrip(b"\x00").endswith(_PNG_END):
        raise ValueError(f"{path}: truncated PNG (no IEND chunk); expected a complete image file")
    if data.startswith(b"\xff\xd8") and b"\xff\xd9" not in data[-64:]:
        raise ValueError(f"{path}: truncated JPEG (no end-of-image marker); expected a complete image file")
    return data


def read_image(path: str | os.PathLike) -> np.ndarray:
    """Decodes a colour image.

    Args:
        path: image file (PNG, JPEG, ... anything OpenCV reads).

    Returns:
        `(H, W, 3)` uint8 RGB.

    Raises:
        FileNotFoundError: no such file.
        ValueError: empty, truncated or undecodable file (the message names it).
    """
    data = _read_bytes(Path(path))
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError(f"{path}: cannot decode image (corrupt or unsupported format); expected a PNG/JPEG image")
    if img.dtype == np.uint16:
        img = (img >> 8).astype(np.uint8)
    elif img.dtype != np.uint8:
        raise ValueError(f"{path}: unsupported pixel type {img.dtype}; expected 8- or 16-bit")
    if img.ndim == 2:
        return np.repeat(img[..., None], 3, axis=2)
    if img.shape[2] == 4:
        img = img[..., :3]
    return np.ascontiguousarray(img[..., ::-1])  # OpenCV decodes BGR


def image_size(path: str | os.PathLike) -> tuple[int, int]:
    """(H, W) of an image, from its header for PNG and JPEG (no decoding), else by decoding."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "image file not found", str(path))
    with open(path, "rb") as f:
        head = f.read(64 * 1024)
    if head.startswith(_PNG_SIG) and len(head) >= 24 and head[12:16] == b"IHDR":
        w, h = struct.unpack(">II", head[16:24])
        return int(h), int(w)
    if head.startswith(b"\xff\xd8"):
        i = 2
        while i + 9 < len(head):
            if head[i] != 0xFF:
                i += 1
                continue
            marker = head[i + 1]
            if marker in (0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF):
                h, w = struct.unpack(">HH", head[i + 5 : i + 9])
                return int(h), int(w)
            if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:
                i += 2
                continue
            i += 2 + struct.unpack(">H", head[i + 2 : i + 4])[0]
    return read_image(path).shape[:2]


def read_depth(path: str | os.PathLike, scale: float) -> np.ndarray:
    """Decodes a 16-bit depth PNG.

    Args:
        path: depth PNG holding `round(depth_m * scale)`, 0 = no depth.
        scale: 256 (KITTI-style extra depth) or 5000 (TUM).

    Returns:
        `(H, W)` float32 z-depth (m), 0 where unknown.
    """
    data = _read_bytes(Path(path))
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None or img.dtype != np.uint16 or img.ndim != 2:
        got = "undecodable" if img is None else f"{img.dtype} with shape {img.shape}"
        raise ValueError(f"{path}: expected a 16-bit single-channel depth PNG, got {got}")
    return img.astype(np.float32) / np.float32(scale)


def write_image(path: str | os.PathLike, rgb: np.ndarray, *, compression: int = 3) -> None:
    """Writes `(H, W, 3)` uint8 RGB as PNG (or any format the suffix names)."""
    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[..., ::-1]), [cv2.IMWRITE_PNG_COMPRESSION, compression]):
        raise OSError(f"{path}: could not write image")


def write_depth(path: str | os.PathLike, depth: np.ndarray, scale: float, *, compression: int = 3) -> None:
    """Writes `(H, W)` z-depth (m) as a 16-bit PNG of `round(depth * scale)`; depths that do not
    fit (beyond 65535 / scale m) are written as 0, like the sky."""
    q = np.round(np.asarray(depth, np.float64) * scale)
    q = np.where((q > 0) & (q <= 65535), q, 0).astype(np.uint16)
    if not cv2.imwrite(str(path), q, [cv2.IMWRITE_PNG_COMPRESSION, compression]):
        raise OSError(f"{path}: could not write depth")
