"""Camera intrinsics from the user: `(fx, fy, cx, cy)`, a 3x3 matrix, a file, or a TUM camera name.

Intrinsics files are plain text: four numbers `fx fy cx cy` or nine (a row-major 3x3 K), on
one or more lines, `#` comments allowed. They describe the images at their native size, with
integer pixel coordinates at pixel centres (OpenCV, KITTI and TUM conventions).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from jaxvo.geometry.intrinsics import scale_intrinsics  # noqa: F401  (JAX-free; re-exported for the loaders)



# TUM RGB-D ships no intrinsics file; these are its documented defaults at 640x480.
FREIBURG = {
    "fr1": (517.3, 516.5, 318.6, 255.3),
    "fr2": (520.9, 521.0, 325.1, 249.7),
    "fr3": (535.4, 539.2, 320.1, 247.6),
    "ros": (525.0, 525.0, 319.5, 239.5),
}
FREIBURG_SIZE = (480, 640)


def make_K(fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """`(3, 3)` float64 pinhole intrinsics."""
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]], np.float64)


def read_intrinsics_file(path: str | os.PathLike) -> np.ndarray:
    """Reads a 4-number (`fx fy cx cy`) or 9-number (3x3) intrinsics file.

    Returns:
        `(3, 3)` float64 K.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "intrinsics file not found", str(path))
    values = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        for tok in re.split(r"[\s,]+", line):
            try:
                values.append(float(tok))
            except ValueError:
                raise ValueError(f"{path}:{n}: cannot parse {tok!r} as a number; expected 'fx fy cx cy' or a 3x3 matrix") from None
    if len(values) == 4:
        return make_K(*values)
    if len(values) == 9:
        K = np.array(values, np.float64).reshape(3, 3)
        if not np.allclose(K[2], [0, 0, 1]):
            raise ValueError(f"{path}: the last row of K must be 0 0 1, got {K[2].tolist()}")
        return K
    raise ValueError(f"{path}: found {len(values)} numbers; expected 4 ('fx fy cx cy') or 9 (a 3x3 K)")


def parse_intrinsics(spec) -> np.ndarray:
    """Intrinsics from `(fx, fy, cx, cy)`, a `(3, 3)` array, or a path to an intrinsics file.

    Returns:
        `(3, 3)` float64 K.
    """
    if isinstance(spec, (str, os.PathLike)):
        return read_intrinsics_file(spec)
    a = np.asarray(spec, np.float64)
    if a.shape == (4,):
        K = make_K(*a)
    elif a.shape == (3, 3):
        K = a.copy()
    else:
        raise ValueError(f"intrinsics must be (fx, fy, cx, cy), a 3x3 matrix or a file, got shape {a.shape}")
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise ValueError(f"intrinsics need positive focal lengths, got fx={K[0, 0]}, fy={K[1, 1]}")
    return K


def freiburg_of(name: str) -> str | None:
    """'fr1' / 'fr2' / 'fr3' from a TUM sequence name ('rgbd_dataset_freiburg2_desk'), else None."""
    m = re.search(r"(?:freiburg|fr)([123])", name.lower())
    return f"fr{m.group(1)}" if m else None
