"""TUM layout and association as TUM's associate.py."""

from __future__ import annotations

import numpy as np
import pytest

from jaxvo.data import open_sequence, synth
from jaxvo.poses.associate import associate
from jaxvo.data.camera import FREIBURG, make_K
from jaxvo.data.tum import open_tum
from jaxvo.poses import files, se3
SIZE = (32, 96)  # as conftest.py


def test_associate_greedy_best_first_one_to_one():
    a = [0.00, 0.10, 0.20, 0.30]
    b = [0.015, 0.093, 0.106, 0.50]
    # 0.10 takes 0.106 (6 ms) over 0.093 (7 ms); 0.093 then has no free partner within 0.02 s
    # (0.10 is taken); 0.20 and 0.30 have none; 0.00 takes 0.015.
    pairs = associate(a, b, max_dt=0.02)
    assert pairs.tolist() == [[0, 0], [1, 2]]


def test_associate_prefers_the_closest_pair_first():
    # b=0.012 is 12 ms from a=0.0 but 2 ms from a=0.01: the better pair wins, a=0.0 goes unmatched.
    assert associate([0.0, 0.01], [0.012], max_dt=0.02).tolist() == [[1, 0]]
    assert associate([0.0], [0.02]).tolist() == []  # exclusive bound, as associate.py
    assert associate([1.0, 2.0], [1.5, 2.5], offset=-0.5, max_dt=0.02).tolist() == [[0, 0], [1, 1]]


def test_associate_unordered_input():
    a = np.array([3.0, 1.0, 2.0])
    b = np.array([2.001, 3.001, 0.999])
    assert associate(a, b).tolist() == [[0, 1], [1, 2], [2, 0]]


def test_tum_round_trip(tum_dir):
    seq = open_sequence(tum_dir)
    plan = synth.make_plan("room_handheld", "00", frames=12, size=SIZE, seed=3)
    assert (seq.kind, seq.num_frames, seq.image_size) == ("tum", 12, SIZE)
    assert seq.meta["intrinsics_from"] == "camera.txt"
    np.testing.assert_allclose(seq.K, plan.K, atol=1e-6)
    np.testing.assert_allclose(seq.stamps, plan.stamps, atol=1e-6)
    assert seq.stamps[0] > 1.3e9 and seq.stamps.dtype == np.float64
    # GT interpolated at the rgb stamps reproduces the rendered poses (groundtruth.txt is %.4f).
    np.testing.assert_allclose(seq.gt_poses[:, :3, 3], plan.T_w_cam[:, :3, 3], atol=1e-3)
    np.testing.assert_allclose(seq.gt_poses[:, :3, :3], plan.T_w_cam[:, :3, :3], atol=2e-3)
    np.testing.assert_array_equal(seq.load_image(4), synth.render_frame(plan, 4)[0])
    d = seq.load_depth(4)
    _, depth = synth.render_frame(plan, 4)
    np.testing.assert_allclose(d, depth, atol=0.5 / 5000 + 1e-6)
    assert all(f is not None for f in seq.depth_files)
    assert np.all(np.abs(seq.meta["depth_stamps"] - seq.stamps) < 0.02)


def test_tum_groundtruth_is_100hz_with_header(tum_dir):
    text = (tum_dir / "groundtruth.txt").read_text().splitlines()
    assert text[0] == "# ground truth trajectory" and text[2] == "# timestamp tx ty tz qx qy qz qw"
    raw = np.loadtxt(tum_dir / "groundtruth.txt")  # %.4f numbers, 8 a line
    np.testing.assert_allclose(np.diff(raw[:, 0]), 0.01, atol=1e-4)
    np.testing.assert_allclose(np.linalg.norm(raw[:, 4:], axis=1), 1, atol=1e-3)
    traj = files.read_tum(tum_dir / "groundtruth.txt")  # the reader of the loader and of eval
    np.testing.assert_allclose(traj.poses[:, :3, 3], raw[:, 1:4])
    np.testing.assert_allclose(traj.poses[:, :3, :3], se3.quat_to_matrix(raw[:, 4:]), atol=1e-12)


def test_tum_freiburg_intrinsics_scaled_to_image_size(tum_dir, tmp_path):
    import shutil

    d = tmp_path / "rgbd_dataset_freiburg2_synth"
    shutil.copytree(tum_dir, d)
    (d / "camera.txt").unlink()
    seq = open_tum(d)
    assert seq.meta["intrinsics_from"] == "fr2"
    fx, fy, cx, cy = FREIBURG["fr2"]
    sx, sy = SIZE[1] / 640, SIZE[0] / 480
    np.testing.assert_allclose(seq.K[0], [fx * sx, 0, (cx + 0.5) * sx - 0.5])
    np.testing.assert_allclose(seq.K[1], [0, fy * sy, (cy + 0.5) * sy - 0.5])
    np.testing.assert_allclose(open_tum(d, intrinsics=(1, 2, 3, 4)).K, make_K(1, 2, 3, 4))
    np.testing.assert_allclose(open_tum(d, camera_name="fr1").K[0, 0], FREIBURG["fr1"][0] * sx)


def test_tum_trim_keeps_the_longest_associated_run(tum_dir, tmp_path):
    import shutil

    d = tmp_path / "seq"
    shutil.copytree(tum_dir, d)
    lines = (d / "groundtruth.txt").read_text().splitlines()
    stamps = [float(l.split()[0]) for l in lines[3:]]
    rgb = open_tum(tum_dir).stamps
    # Remove the ground truth around frame 2: frames 3.. form the longest associated run.
    keep = [l for l, s in zip(lines[3:], stamps) if abs(s - rgb[2]) > 0.03]
    (d / "groundtruth.txt").write_text("\n".join(lines[:3] + keep) + "\n")
    with pytest.raises(ValueError, match=r"groundtruth.txt: no pose within 0.02 s of rgb frame 2"):
        open_tum(d)
    seq = open_tum(d, on_missing_gt="trim")
    assert seq.meta["trim"] == (3, 12) and seq.num_frames == 9
    assert open_tum(d, on_missing_gt="ignore").gt_poses is None
