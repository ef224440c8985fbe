"""`open_sequence`: one entry point that recognises what a spec names and opens it.

Recognition order: a directory with `image_2/` (KITTI), with `rgb.txt` (TUM), with images
(folder); a file with a video suffix or that OpenCV opens (video); otherwise an id under
`data_root` (KITTI `<root>/sequences/<id>`, or any of the above at `<root>/<id>`).
"""

from __future__ import annotations

import os
from pathlib import Path

from jaxvo.data import folder, kitti, tum
from jaxvo.data.image_io import IMAGE_SUFFIXES
from jaxvo.data.sequence import Sequence


def open_sequence(spec: str | os.PathLike, *, data_root: str | os.PathLike | None = None, intrinsics=None, camera: str | None = None, **options) -> Sequence:
    """Opens a KITTI or TUM sequence, an image folder or a video.

    Args:
        spec: a KITTI sequence directory or id (with `data_root`), a TUM sequence directory,
            an image folder or a video file.
        data_root: dataset root for ids (KITTI: holds `sequences/` and `poses/`).
        intrinsics: `(fx, fy, cx, cy)`, a 3x3 K or a file; required for folders and videos
            (unless they hold intrinsics.txt), an override for KITTI and TUM.
        camera: TUM camera defaults 'fr1' / 'fr2' / 'fr3' / 'ros'.
        **options: passed to the loader: `fps` (folder, video), `max_dt`, `on_missing_gt` (TUM).

    Returns:
        the Sequence.

    Raises:
        FileNotFoundError: nothing at `spec`.
        ValueError: malformed content (the message names the file and line).
    """
    p = Path(spec)
    if not p.exists() and data_root is not None:
        for cand in (Path(data_root) / "sequences" / str(spec), Path(data_root) / str(spec)):
            if cand.exists():
                p = cand
                break
        else:
            raise FileNotFoundError(2, f"no sequence {str(spec)!r} under the data root (expected <root>/sequences/{spec}/ or <root>/{spec})", str(data_root))
    if p.is_dir():
        if (p / "image_2").is_dir() or (p / "calib.txt").is_file():
            return kitti.open_kitti(p, intrinsics=intrinsics)
        if (p / "rgb.txt").is_file():
            return tum.open_tum(p, intrinsics=intrinsics, camera_name=camera, **options)
        if any(f.suffix.lower() in IMAGE_SUFFIXES for f in p.iterdir()):
            return folder.open_folder(p, intrinsics=intrinsics, **options)
        raise ValueError(f"{p}: not a sequence; expected a KITTI sequence (image_2/, calib.txt, times.txt), a TUM sequence (rgb.txt) or a folder of images")
    if p.is_file():
        if p.suffix.lower() in IMAGE_SUFFIXES:
            raise ValueError(f"{p}: a single image is not a sequence; pass its folder")
        return folder.open_video(p, intrinsics=intrinsics, **options)
    raise FileNotFoundError(2, "no such sequence (directory, video file or id with a data root)", str(p))
