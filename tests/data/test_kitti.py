"""KITTI layout: what the renderer writes, the loader reads back exactly."""

from __future__ import annotations

import numpy as np

from jaxvo.data import kitti, open_sequence, synth
from jaxvo.poses import files, se3
SIZE = (32, 96)  # as conftest.py


def test_kitti_round_trip_images_depth_and_intrinsics(kitti_root):
    seq = open_sequence("00", data_root=kitti_root)
    plan = synth.make_plan("town_sunny", "00", frames=12, size=SIZE, seed=3)
    assert (seq.kind, seq.name, seq.num_frames, seq.image_size) == ("kitti", "00", 12, SIZE)
    np.testing.assert_allclose(seq.K, plan.K, rtol=1e-9)
    np.testing.assert_allclose(seq.stamps, np.arange(12) * 0.1)
    rgb, depth = synth.render_frame(plan, 5)
    np.testing.assert_array_equal(seq.load_image(5), rgb)
    d = seq.load_depth(5)
    ok = (depth > 0) & (depth < 255)
    assert d.dtype == np.float32 and d.shape == SIZE
    np.testing.assert_allclose(d[ok], depth[ok], atol=0.5 / 256 + 1e-6)


def test_kitti_gt_is_for_cam2_with_identity_first_pose(kitti_root):
    seq = open_sequence(kitti_root / "sequences" / "00")
    plan = synth.make_plan("town_sunny", "00", frames=12, size=SIZE, seed=3)
    np.testing.assert_allclose(seq.gt_poses[0], np.eye(4), atol=1e-9)
    # Relative motions equal those of the rendered cam2 (to the %e precision of poses/XX.txt).
    for i, j in [(0, 1), (3, 7), (10, 11)]:
        rel = se3.inverse(seq.gt_poses[i]) @ seq.gt_poses[j]
        ref = se3.inverse(plan.T_w_cam[i]) @ plan.T_w_cam[j]
        np.testing.assert_allclose(rel, ref, atol=2e-5)
    np.testing.assert_allclose(seq.meta["T_cam0_cam"][:3, 3], [-0.06, 0, 0], atol=1e-9)


def test_kitti_calib_has_pykitti_keys(kitti_root):
    calib = kitti.read_calib(kitti_root / "sequences" / "00" / "calib.txt")
    assert set(calib) == {"P0", "P1", "P2", "P3", "Tr"}
    # P2 = K [I | t2] with t2 = 6 cm: fx * 0.06 in the last column, as KITTI's 45.38 px at 1241 px.
    np.testing.assert_allclose(calib["P2"][0, 3], calib["P2"][0, 0] * 0.06)


def test_kitti_poses_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    T = se3.from_rt(np.linalg.qr(rng.normal(size=(4, 3, 3)))[0], rng.normal(size=(4, 3)))
    files.write_kitti(tmp_path / "p.txt", T, fmt="e")  # as the renderer writes poses/XX.txt
    np.testing.assert_allclose(files.read_kitti(tmp_path / "p.txt"), T, atol=1e-5)
