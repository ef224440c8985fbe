"""KITTI and TUM trajectory files: round trips, errors naming file and line, the writer."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxvo.poses import files, se3

from .helpers import REAL, random_rotation, synthetic_drive


def test_real_files_read_with_expected_sizes(kitti00, fr2desk):
    gt, est = kitti00
    assert gt.shape == est.shape == (4541, 4, 4)
    np.testing.assert_array_equal(gt[:, 3], np.tile([0, 0, 0, 1.0], (4541, 1)))
    tum_gt, tum_est = fr2desk
    assert len(tum_gt.stamps) == 20956  # 20,957 lines, one stamp repeated
    assert len(tum_est.stamps) == 2893
    assert np.all(np.diff(tum_gt.stamps) > 0)


def test_tum_repeated_stamp_keeps_last_line_with_warning():
    with pytest.warns(UserWarning, match="line 10863 repeats line 10862"):
        traj = files.read_tum(REAL / "fr2_desk_groundtruth.txt")
    k = np.searchsorted(traj.stamps, 1311868229.5760)
    np.testing.assert_allclose(traj.poses[k, :3, 3], [1.4044, 0.9614, 1.3683])


def test_kitti_round_trip_is_exact(tmp_path):
    poses = synthetic_drive(20, seed=1)
    path = tmp_path / "traj.txt"
    files.write_kitti(path, poses)
    np.testing.assert_array_equal(files.read_kitti(path), poses)
    assert files.detect_format(path) == "kitti"


def test_tum_round_trip(tmp_path):
    poses = synthetic_drive(20, seed=2)
    stamps = 1311868163.8697 + np.arange(20) / 30.0
    path = tmp_path / "traj.tum"
    files.write_tum(path, stamps, poses)
    back = files.read_tum(path)
    np.testing.assert_array_equal(back.stamps, stamps)
    np.testing.assert_allclose(back.poses, poses, atol=1e-12)
    assert files.detect_format(path) == "tum"


def _rotation_near(rng, angle):
    """A rotation by `angle` about a random axis."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return se3.quat_to_matrix(np.concatenate([np.sin(angle / 2) * axis,
                                                    [np.cos(angle / 2)]]))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), angle=st.sampled_from([None, 0.0, 1e-9, np.pi,
                                                               np.pi - 1e-9]))
def test_rotation_quaternion_round_trip_at_all_angles(seed, angle):
    rng = np.random.default_rng(seed)
    R = random_rotation(rng) if angle is None else _rotation_near(rng, angle)
    q = se3.matrix_to_quat(R)
    assert q[3] >= 0 and np.linalg.norm(q) == pytest.approx(1.0)
    np.testing.assert_allclose(se3.quat_to_matrix(q), R, atol=1e-12)


def test_tum_reader_skips_comments_blank_nan_and_zero_quaternion_lines(tmp_path):
    path = tmp_path / "t.txt"
    path.write_text(
        "# timestamp tx ty tz qx qy qz qw\n"
        "\n"
        "1.0 1 2 3 0 0 0 2\n"          # unnormalised: normalised on reading
        "2.0,1,2,3,0,0,0,1\n"          # commas, as TUM's tools accept
        "3.0 nan 2 3 0 0 0 1\n"
        "4.0 1 2 3 0 0 0 0\n"
        "5.0\t1 2 3 0 0 1 0\n"
    )
    with pytest.warns(UserWarning, match="skipped 2 line"):
        traj = files.read_tum(path)
    np.testing.assert_array_equal(traj.stamps, [1.0, 2.0, 5.0])
    np.testing.assert_allclose(traj.poses[0, :3, :3], np.eye(3))
    np.testing.assert_allclose(traj.poses[2, :3, :3], np.diag([-1.0, -1.0, 1.0]), atol=1e-15)


@pytest.mark.parametrize("reader,good,bad,message", [
    (files.read_kitti, " ".join(["0"] * 12), " ".join(["0"] * 11),
     "expected 12 numbers, got 11"),
    (files.read_kitti, " ".join(["0"] * 12), " ".join(["0"] * 11 + ["x1"]),
     "cannot parse 'x1'"),
    (files.read_kitti, " ".join(["0"] * 12), " ".join(["0"] * 11 + ["inf"]), "non-finite"),
    (files.read_tum, "0 0 0 0 0 0 0 1", "1 0 0 0 0 0 1", "expected 8 numbers, got 7"),
    (files.read_tum, "0 0 0 0 0 0 0 1", "1 0 0 0 0 0 0 one", "cannot parse 'one'"),
])
def test_bad_line_error_names_file_and_line(tmp_path, reader, good, bad, message):
    path = tmp_path / "bad.txt"
    path.write_text(f"{good}\n# a comment\n{bad}\n{good}\n")
    with pytest.raises(ValueError, match=message) as info:
        reader(path)
    assert f"{path}:3:" in str(info.value)


def test_empty_file_and_undetectable_format_raise(tmp_path):
    empty = tmp_path / "empty.txt"
    empty.write_text("# nothing\n\n")
    with pytest.raises(ValueError, match="no poses"):
        files.read_kitti(empty)
    with pytest.raises(ValueError, match="no poses"):
        files.detect_format(empty)
    odd = tmp_path / "odd.txt"
    odd.write_text("1 2 3\n")
    with pytest.raises(ValueError, match=rf"{odd}:1: cannot detect .* 3 columns"):
        files.read_trajectory(odd)


def test_missing_file_raises_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        files.read_trajectory(tmp_path / "nope.txt")


def test_trajectory_writer_flushes_every_pose_and_appends(tmp_path):
    poses = synthetic_drive(6, seed=3)
    k, t = tmp_path / "traj_kitti.txt", tmp_path / "traj_tum.txt"
    w = files.TrajectoryWriter(k, t)
    for i in range(3):
        w.write(poses[i], stamp=0.1 * i)
        # Readable while still open: what an interrupted run leaves behind.
        assert len(files.read_kitti(k)) == i + 1
        assert len(files.read_tum(t).stamps) == i + 1
    w.close()
    with files.TrajectoryWriter(k, t, append=True) as w:
        assert w.count == 3
        for i in range(3, 6):
            w.write(poses[i])  # no stamp: the frame index
    np.testing.assert_array_equal(files.read_kitti(k), poses)
    back = files.read_tum(t)
    np.testing.assert_allclose(back.stamps, [0.0, 0.1, 0.2, 3.0, 4.0, 5.0])
    np.testing.assert_allclose(back.poses, poses, atol=1e-12)
    assert t.read_text().count("#") == 1  # one header, not one per session


def test_trajectory_writer_rejects_bad_pose_shape(tmp_path):
    with files.TrajectoryWriter(tmp_path / "a.txt", tmp_path / "b.txt") as w:
        with pytest.raises(ValueError, match=r"shape \(4, 4\)"):
            w.write(np.eye(3))
