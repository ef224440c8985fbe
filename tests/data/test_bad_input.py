"""Every bad input gets one clear error naming the file (and line) and what was expected."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest

from jaxvo.data import open_sequence
from jaxvo.data.tum import open_tum


@pytest.fixture
def kitti_copy(kitti_root, tmp_path):
    shutil.copytree(kitti_root, tmp_path / "k")
    return tmp_path / "k" / "sequences" / "00"


@pytest.fixture
def tum_copy(tum_dir, tmp_path):
    return shutil.copytree(tum_dir, tmp_path / "t")


def test_missing_directory(tmp_path):
    with pytest.raises(FileNotFoundError) as e:
        open_sequence(tmp_path / "nope")
    assert "nope" in e.value.filename
    with pytest.raises(FileNotFoundError, match=r"sequences/07"):
        open_sequence("07", data_root=tmp_path)


def test_missing_calib_and_times(kitti_copy):
    (kitti_copy / "times.txt").unlink()
    with pytest.raises(FileNotFoundError) as e:
        open_sequence(kitti_copy)
    assert e.value.filename.endswith("times.txt") and "one time per line" in e.value.strerror
    (kitti_copy / "calib.txt").unlink()
    with pytest.raises(FileNotFoundError) as e:
        open_sequence(kitti_copy)
    assert e.value.filename.endswith("calib.txt")


def test_calib_without_p2(kitti_copy):
    text = (kitti_copy / "calib.txt").read_text().splitlines()
    (kitti_copy / "calib.txt").write_text("\n".join(l for l in text if not l.startswith("P2")) + "\n")
    with pytest.raises(ValueError, match=r"calib.txt: no P2 \(found P0, P1, P3, Tr\); expected 'P2: ' with 12 numbers"):
        open_sequence(kitti_copy)


def test_calib_malformed_line_is_named(kitti_copy):
    text = (kitti_copy / "calib.txt").read_text().splitlines()
    text[2] = "P2: 1 2 3"
    (kitti_copy / "calib.txt").write_text("\n".join(text) + "\n")
    with pytest.raises(ValueError, match=r"calib.txt:3: found 3 numbers, expected 12"):
        open_sequence(kitti_copy)


def test_fewer_images_than_poses(kitti_copy):
    (kitti_copy / "image_2" / "000011.png").unlink()
    (kitti_copy / "depth_2" / "000011.png").unlink()
    lines = (kitti_copy / "times.txt").read_text().splitlines()[:-1]
    (kitti_copy / "times.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"poses/00.txt: 12 poses but .*image_2 has 11 images \(fewer images than poses\)"):
        open_sequence(kitti_copy)


def test_times_count_mismatch(kitti_copy):
    (kitti_copy / "image_2" / "000011.png").unlink()
    with pytest.raises(ValueError, match=r"times.txt: 12 times but .*image_2 has 11 images"):
        open_sequence(kitti_copy)


def test_truncated_image(kitti_copy):
    f = kitti_copy / "image_2" / "000004.png"
    f.write_bytes(f.read_bytes()[:200])
    seq = open_sequence(kitti_copy)  # the header is intact: the open succeeds ...
    with pytest.raises(ValueError, match=r"000004.png: truncated PNG"):
        seq.load_image(4)  # ... and the load names the file


def test_unreadable_image(kitti_copy):
    (kitti_copy / "image_2" / "000002.png").write_bytes(b"not an image at all")
    with pytest.raises(ValueError, match=r"000002.png: cannot decode image"):
        open_sequence(kitti_copy)


def test_images_of_different_sizes(kitti_copy):
    cv2.imwrite(str(kitti_copy / "image_2" / "000007.png"), np.zeros((20, 30, 3), np.uint8))
    with pytest.raises(ValueError, match=r"000007.png: image is 20x30, expected 32x96 like 000000.png"):
        open_sequence(kitti_copy)


def test_unassociable_tum_stamps(tum_copy):
    lines = (tum_copy / "groundtruth.txt").read_text().splitlines()
    shifted = lines[:3] + [f"{float(l.split()[0]) + 100:.4f} " + l.split(" ", 1)[1] for l in lines[3:]]
    (tum_copy / "groundtruth.txt").write_text("\n".join(shifted) + "\n")
    with pytest.raises(ValueError, match=r"groundtruth.txt: no pose within 0.02 s of rgb frame 0 .*rgb.txt line 4\); 12 of 12 frames unassociated"):
        open_tum(tum_copy)
    with pytest.raises(ValueError, match=r"no rgb stamp .* is within 0.02 s"):
        open_tum(tum_copy, on_missing_gt="trim")


def test_tum_malformed_and_missing_entries(tum_copy):
    text = (tum_copy / "rgb.txt").read_text().splitlines()
    bad = text[:5] + ["1311868163.9 rgb/missing.png"] + text[5:]
    (tum_copy / "rgb.txt").write_text("\n".join(bad) + "\n")
    with pytest.raises(FileNotFoundError) as e:
        open_tum(tum_copy)
    assert "rgb.txt:6" in e.value.strerror and e.value.filename.endswith("missing.png")
    (tum_copy / "rgb.txt").write_text("\n".join(text[:4] + ["garbage"] + text[4:]) + "\n")
    with pytest.raises(ValueError, match=r"rgb.txt:5: expected 'timestamp filename'"):
        open_tum(tum_copy)
    gt = (tum_copy / "groundtruth.txt").read_text().splitlines()
    (tum_copy / "rgb.txt").write_text("\n".join(text) + "\n")
    (tum_copy / "groundtruth.txt").write_text("\n".join(gt[:4] + ["1 2 3"] + gt[4:]) + "\n")
    with pytest.raises(ValueError, match=r"groundtruth.txt:5: expected 8 numbers, got 3 \(timestamp tx ty tz qx qy qz qw\)"):
        open_tum(tum_copy)


def test_tum_without_any_camera(tum_copy):
    (tum_copy / "camera.txt").unlink()
    with pytest.raises(ValueError, match="cannot tell the camera"):
        open_tum(tum_copy)


def test_video_that_cannot_be_opened(tmp_path):
    f = tmp_path / "broken.mp4"
    f.write_bytes(b"\x00" * 1000)
    with pytest.raises(ValueError, match=r"broken.mp4: cannot open video"):
        open_sequence(f, intrinsics=(1, 1, 1, 1))


def test_folder_without_intrinsics(tmp_path):
    for i in range(3):
        cv2.imwrite(str(tmp_path / f"{i}.png"), np.zeros((8, 8, 3), np.uint8))
    with pytest.raises(ValueError, match=r"intrinsics are required"):
        open_sequence(tmp_path)
    (tmp_path / "intrinsics.txt").write_text("1 2 x 4\n")
    with pytest.raises(ValueError, match=r"intrinsics.txt:1: cannot parse 'x'"):
        open_sequence(tmp_path)
    (tmp_path / "intrinsics.txt").write_text("1 2 3\n")
    with pytest.raises(ValueError, match=r"found 3 numbers; expected 4"):
        open_sequence(tmp_path)


def test_not_a_sequence(tmp_path):
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(ValueError, match="not a sequence"):
        open_sequence(tmp_path)
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((8, 8, 3), np.uint8))
    with pytest.raises(ValueError, match="a single image is not a sequence"):
        open_sequence(tmp_path / "a.png")
