"""Image folders and videos: the user's own camera, with intrinsics given explicitly."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from jaxvo.data import open_sequence
from jaxvo.data.camera import make_K


def _frames(n=5, h=24, w=40):
    rng = np.random.default_rng(0)
    return [rng.integers(0, 255, (h, w, 3), dtype=np.uint8) for _ in range(n)]


def test_folder_natural_order_and_intrinsics_file(tmp_path):
    frames = _frames()
    for i, f in enumerate(frames):
        cv2.imwrite(str(tmp_path / f"img{[0, 1, 2, 10, 11][i]}.png"), f[..., ::-1])
    (tmp_path / "intrinsics.txt").write_text("# fx fy cx cy\n50 51 19.5 11.5\n")
    seq = open_sequence(tmp_path, fps=20)
    assert seq.kind == "folder" and [f.name for f in seq.image_files] == ["img0.png", "img1.png", "img2.png", "img10.png", "img11.png"]
    np.testing.assert_allclose(seq.K, make_K(50, 51, 19.5, 11.5))
    np.testing.assert_allclose(seq.stamps, np.arange(5) / 20)
    np.testing.assert_array_equal(seq.load_image(3), frames[3])
    assert seq.gt_poses is None and not seq.has_depth


def test_folder_flags_override_and_3x3_file(tmp_path):
    for i, f in enumerate(_frames(3)):
        cv2.imwrite(str(tmp_path / f"{i:03d}.jpg"), f)
    (tmp_path / "K.txt").write_text("10 0 5\n0 11 6\n0 0 1\n")
    np.testing.assert_allclose(open_sequence(tmp_path, intrinsics=tmp_path / "K.txt").K, make_K(10, 11, 5, 6))
    np.testing.assert_allclose(open_sequence(tmp_path, intrinsics=(1, 2, 3, 4)).K, make_K(1, 2, 3, 4))


def test_video_round_trip(tmp_path):
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 15, (40, 24))
    assert writer.isOpened()
    yy, xx = np.mgrid[0:24, 0:40]
    frames = [np.stack([xx * 5 + 10 * i, yy * 8, np.full_like(xx, 40 * i)], -1).astype(np.uint8) for i in range(6)]  # smooth: MJPG-friendly
    for f in frames:
        writer.write(np.ascontiguousarray(f[..., ::-1]))
    writer.release()
    seq = open_sequence(path, intrinsics=(30, 30, 19.5, 11.5))
    assert (seq.kind, seq.num_frames, seq.image_size) == ("video", 6, (24, 40))
    np.testing.assert_allclose(seq.stamps, np.arange(6) / 15)
    # MJPG is lossy: compare loosely, and random access (backwards too) returns the same frames.
    a, b = seq.load_image(4), seq.load_image(1)
    assert np.abs(a.astype(int) - frames[4]).mean() < 6 and np.abs(b.astype(int) - frames[1]).mean() < 6
    np.testing.assert_array_equal(seq.load_image(4), a)


def test_open_sequence_recognises_kitti_and_tum(kitti_root, tum_dir):
    assert open_sequence(kitti_root / "sequences" / "00").kind == "kitti"
    assert open_sequence("rgbd_dataset_synth_00", data_root=tum_dir.parent).kind == "tum"
    with pytest.raises(IndexError):
        open_sequence(tum_dir).load_image(99)
