"""The classical monocular baseline: two-view geometry against a NumPy oracle, the tracker,
and `jaxvo baseline` on rendered sequences (accuracy, files, failed frames, bad input)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

from jaxvo.classical import BaselineConfig, TrackConfig, initial_state, run_baseline, track, vo_step
from jaxvo.classical import tracks as tracks_mod
from jaxvo.classical.two_view import ESTIMATORS, FAIL_PARALLAX, FAIL_TRACKS, invert_opencv_pose, relative_pose
from jaxvo.cli import main
from jaxvo.data import open_sequence, synth
from jaxvo.eval import read_trajectory

SIZE = (128, 416)  # big enough for corners; 12 frames render in about a second
FRAMES = 12


def _rot_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle (deg) of R_a^T R_b."""
    c = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def _relative(poses: np.ndarray) -> np.ndarray:
    """`(T, 4, 4)` T_world_cam -> `(T - 1, 4, 4)` T_prev_cur."""
    return np.linalg.inv(poses[:-1]) @ poses[1:]


def _se3(axis, deg, t) -> np.ndarray:
    """T from an axis-angle (deg) rotation and a translation."""
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.radians(deg) * np.asarray(axis, np.float64) / np.linalg.norm(axis))[0]
    T[:3, 3] = t
    return T


def _project(K, X):
    """`(P, 3)` camera points -> `(P, 2)` pixels."""
    u = X @ K.T
    return u[:, :2] / u[:, 2:]


# --- two-view geometry against a NumPy oracle (no renderer) -----------------------------------

@pytest.mark.parametrize("estimator", sorted(ESTIMATORS))
def test_relative_pose_recovers_known_motion_with_unit_translation(estimator):
    rng = np.random.default_rng(0)
    K = np.array([[300.0, 0, 208], [0, 300.0, 64], [0, 0, 1]])
    T_prev_cur = _se3((0.2, 1.0, -0.1), 2.0, (0.15, -0.05, 0.8))  # the current camera in the previous one
    X_prev = np.c_[rng.uniform(-6, 6, 400), rng.uniform(-2, 2, 400), rng.uniform(4, 30, 400)]
    T_cur_prev = np.linalg.inv(T_prev_cur)
    X_cur = X_prev @ T_cur_prev[:3, :3].T + T_cur_prev[:3, 3]  # p_cur = T_cur_prev p_prev
    p_prev = _project(K, X_prev) + rng.normal(0, 0.1, (400, 2))
    p_cur = _project(K, X_cur) + rng.normal(0, 0.1, (400, 2))
    p_cur[:60] = rng.uniform((0, 0), (416, 128), (60, 2))  # 15 % gross outliers
    res = relative_pose(p_prev, p_cur, K, estimator=estimator, ransac_px=0.5)
    assert res.failure is None and res.inliers >= 300
    # Plain RANSAC keeps its best minimal-sample model unrefined; MAGSAC++ and LMedS refine it.
    rot_deg, t_deg = (0.3, 5.0) if estimator == "ransac" else (0.1, 1.0)
    assert _rot_deg(res.T_prev_cur[:3, :3], T_prev_cur[:3, :3]) < rot_deg
    t_true = T_prev_cur[:3, 3] / np.linalg.norm(T_prev_cur[:3, 3])
    np.testing.assert_allclose(np.linalg.norm(res.T_prev_cur[:3, 3]), 1.0, atol=1e-9)
    assert res.T_prev_cur[:3, 3] @ t_true > np.cos(np.radians(t_deg))


def test_far_points_count_as_cheirality_inliers():
    # Driving: a 0.5 m step, points out to 300 m. OpenCV's default depth cut of 50 baselines
    # (25 m) would drop most of them and fail a good pair; max_depth keeps them.
    rng = np.random.default_rng(2)
    K = np.array([[240.0, 0, 208], [0, 240.0, 64], [0, 0, 1]])
    T_prev_cur = _se3((0, 1, 0), 0.5, (0.0, 0.0, 0.5))
    X_prev = np.c_[rng.uniform(-20, 20, 300), rng.uniform(-3, 1.5, 300), rng.uniform(5, 300, 300)]
    T_cur_prev = np.linalg.inv(T_prev_cur)
    X_cur = X_prev @ T_cur_prev[:3, :3].T + T_cur_prev[:3, 3]
    p_prev, p_cur = _project(K, X_prev), _project(K, X_cur)
    res = relative_pose(p_prev, p_cur, K, min_flow_px=0.0)
    assert res.failure is None and _rot_deg(res.T_prev_cur[:3, :3], T_prev_cur[:3, :3]) < 0.05
    assert relative_pose(p_prev, p_cur, K, min_flow_px=0.0, max_depth=50.0).failure == "few_inliers"


def test_invert_opencv_pose_maps_current_points_into_previous_frame():
    # OpenCV: x_cur = R x_prev + t; T_prev_cur must send x_cur back to x_prev.
    R = cv2.Rodrigues(np.array([0.1, -0.2, 0.05]))[0]
    t = np.array([0.3, 0.1, -0.9])
    x_prev = np.array([1.0, -2.0, 7.0])
    x_cur = R @ x_prev + t
    T = invert_opencv_pose(R, t)
    np.testing.assert_allclose(T[:3, :3] @ x_cur + T[:3, 3], x_prev, atol=1e-12)
    np.testing.assert_allclose(T[3], [0, 0, 0, 1])


def test_relative_pose_fails_without_parallax_or_points():
    rng = np.random.default_rng(1)
    K = np.array([[300.0, 0, 160], [0, 300.0, 120], [0, 0, 1]])
    p = rng.uniform(0, 300, (100, 2))
    assert relative_pose(p, p, K).failure == FAIL_PARALLAX  # identical frames
    assert relative_pose(p[:4], p[:4] + 5, K).failure == FAIL_TRACKS
    with pytest.raises(ValueError, match="estimator"):
        relative_pose(p, p + 1, K, estimator="nope")


# --- tracker -----------------------------------------------------------------------------------

def _texture(h=96, w=128, seed=0):
    """A smooth random texture with plenty of corners, `(H, W)` uint8."""
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 255, (h // 4, w // 4), dtype=np.uint8)
    return cv2.GaussianBlur(cv2.resize(small, (w, h), interpolation=cv2.INTER_NEAREST), (5, 5), 1.0)


def test_klt_tracks_a_known_shift_and_redetects_when_thin():
    a = _texture()
    b = np.roll(a, (2, 3), axis=(0, 1))  # content moves +3 px in x, +2 px in y
    cfg = TrackConfig(features=200, redetect_below=50)
    state, prev, cur = track(tracks_mod.initial_state(), a, cfg)
    assert len(prev) == 0 and len(state.points) > 50  # frame 0: detection only
    state = state._replace(points=state.points[:5])  # fewer than redetect_below: detect afresh in `a`
    state, prev, cur = track(state, b, cfg)
    assert len(prev) > 50
    inner = (prev[:, 0] > 8) & (prev[:, 0] < 120) & (prev[:, 1] > 8) & (prev[:, 1] < 88)  # away from the wrap
    np.testing.assert_allclose(np.median(cur[inner] - prev[inner], axis=0), [3.0, 2.0], atol=0.1)


# --- the baseline on rendered sequences ---------------------------------------------------------

@pytest.fixture(scope="module")
def town(tmp_path_factory):
    """town_sunny 09 (driving, KITTI layout), FRAMES frames at SIZE: the sequence directory."""
    root = tmp_path_factory.mktemp("baseline_kitti")
    return synth.write_sequence("town_sunny", root, "09", frames=FRAMES, size=SIZE, seed=0, workers=1)


@pytest.fixture(scope="module")
def town_run(town, tmp_path_factory):
    """`jaxvo baseline --json` on the town sequence: (metrics, out dir)."""
    out = tmp_path_factory.mktemp("baseline_out")
    return _cli_json(["--seq", str(town), "--out", str(out)]), out


def _cli_json(args: list[str]) -> dict:
    """Runs `jaxvo baseline ... --json --no-progress` in-process; returns the printed metrics."""
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["baseline", *args, "--json", "--no-progress"]) == 0
    return json.loads(buf.getvalue())


def test_baseline_rotation_and_translation_direction_match_ground_truth(town, town_run):
    m, out = town_run
    gt = open_sequence(town).gt_poses
    est = read_trajectory(out / "poses_kitti.txt", "kitti").poses
    rel_gt, rel_est = _relative(gt), _relative(est)
    rot = np.array([_rot_deg(a[:3, :3], b[:3, :3]) for a, b in zip(rel_gt, rel_est)])
    cos = np.array([a[:3, 3] @ b[:3, 3] / np.linalg.norm(a[:3, 3]) for a, b in zip(rel_gt, rel_est)])
    assert m["failed_frames"] == 0
    assert rot.max() < 1.0 and rot.mean() < 0.3, rot  # deg per frame; measured: max 0.26, mean 0.09
    assert cos.min() > 0.8 and np.median(cos) > 0.97, cos  # forward driving, the right way round
    np.testing.assert_allclose(np.linalg.norm(rel_est[:, :3, 3], axis=1), 1.0, atol=1e-9)  # unit steps


def test_baseline_writes_adapt_formats_and_metrics(town, town_run):
    m, out = town_run
    seq = open_sequence(town)
    kitti = read_trajectory(out / "poses_kitti.txt", "kitti")
    tum = read_trajectory(out / "poses_tum.txt", "tum")
    assert kitti.poses.shape == tum.poses.shape == (FRAMES, 4, 4)
    np.testing.assert_allclose(kitti.poses[0], np.eye(4), atol=1e-12)
    np.testing.assert_allclose(tum.poses, kitti.poses, atol=1e-5)
    np.testing.assert_allclose(tum.stamps, seq.stamps, atol=1e-6)
    on_disk = json.loads((out / "metrics.json").read_text())
    assert on_disk == m
    assert (m["frames"], m["kind"], m["resolution"], m["size"], m["native_size"]) == (FRAMES, "kitti", "native", list(SIZE), list(SIZE))
    for key in ("fps", "failed_frames", "failures", "t_err", "r_err", "ate_rmse", "align", "protocol", "eval"):
        assert key in m, key
    assert m["align"] == "scale" and m["eval"]["format"] == "kitti" and np.isfinite(m["t_err"])


def test_baseline_explicit_size_is_recorded(town, tmp_path):
    m = _cli_json(["--seq", str(town), "--out", str(tmp_path), "--size", "64", "208", "--features", "400"])
    assert (m["resolution"], m["size"], m["native_size"], m["features"]) == ("explicit", [64, 208], list(SIZE), 400)
    assert read_trajectory(tmp_path / "poses_kitti.txt", "kitti").poses.shape == (FRAMES, 4, 4)


def test_failed_frames_are_counted_and_repeat_the_last_motion(town, tmp_path):
    # A folder: 6 rendered frames, frame 3 duplicated (no parallax), then two blank frames (no corners).
    seq = open_sequence(town)
    src = list(seq.image_files)
    order = [src[0], src[1], src[2], src[3], src[3], src[4], src[5]]
    folder = tmp_path / "frames"
    folder.mkdir()
    for i, f in enumerate(order):
        shutil.copy(f, folder / f"{i:03d}.png")
    blank = np.full((*SIZE, 3), 128, np.uint8)
    for i in (7, 8):
        cv2.imwrite(str(folder / f"{i:03d}.png"), blank)
    fx, fy, cx, cy = seq.K[0, 0], seq.K[1, 1], seq.K[0, 2], seq.K[1, 2]
    fseq = open_sequence(folder, intrinsics=(fx, fy, cx, cy))
    m = run_baseline(fseq, BaselineConfig(), out_dir=tmp_path / "out", progress=False)
    rel = _relative(read_trajectory(tmp_path / "out" / "poses_kitti.txt", "kitti").poses)
    assert m["frames"] == 9 and "eval" not in m  # a folder has no ground truth
    assert m["failures"]["no_parallax"] == 1 and m["failed_frames"] == 3, m["failures"]
    np.testing.assert_allclose(rel[3], rel[2], atol=1e-6)  # the duplicate repeats 2 -> 3
    np.testing.assert_allclose(rel[6], rel[5], atol=1e-6)  # so do the blank frames, 4 -> 5
    np.testing.assert_allclose(rel[7], rel[5], atol=1e-6)
    assert not np.allclose(rel[4], rel[3])  # and tracking resumes after the duplicate


def test_vo_step_failure_keeps_the_last_motion():
    a = _texture()
    state, T0, res0 = vo_step(initial_state(), a, np.eye(3), BaselineConfig())
    assert res0 is None and np.array_equal(T0, np.eye(4))
    last = _se3((0, 1, 0), 1.0, (0, 0, 1))
    state, T, res = vo_step(state._replace(last_rel=last), a, np.eye(3), BaselineConfig())
    assert res.failure == FAIL_PARALLAX and np.array_equal(T, last) and np.array_equal(state.last_rel, last)


def test_baseline_on_tum_layout_reports_tum_metrics(tmp_path):
    d = synth.write_sequence("room_handheld", tmp_path, "00", frames=8, size=(120, 160), seed=0, workers=1)
    m = _cli_json(["--seq", str(d), "--out", str(tmp_path / "out")])
    assert (m["kind"], m["frames"]) == ("tum", 8) and "rpe_trans_rmse" in m and "ate_rmse" in m
    # Handheld at 30 Hz is almost pure rotation: frame-to-frame E often fails, and a trajectory
    # that never moves cannot be scale-aligned; that is reported, not raised.
    assert m["eval"]["format"] == "tum" if "eval" in m else "scale" in m["eval_error"]
    assert read_trajectory(tmp_path / "out" / "poses_tum.txt", "tum").poses.shape == (8, 4, 4)


def test_baseline_on_video_without_ground_truth_imports_no_jax(town, tmp_path):
    seq = open_sequence(town)
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (SIZE[1], SIZE[0]))
    for i in range(6):
        writer.write(np.ascontiguousarray(seq.load_image(i)[..., ::-1]))
    writer.release()
    k = f"{seq.K[0, 0]},{seq.K[1, 1]},{seq.K[0, 2]},{seq.K[1, 2]}"
    code = ("import sys, json; from jaxvo.cli import main; "
            f"rc = main(['baseline', '--seq', {str(path)!r}, '--intrinsics', {k!r}, '--out', {str(tmp_path / 'out')!r}, "
            "'--json', '--no-progress']); assert rc == 0; assert 'jax' not in sys.modules, 'jax imported'")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    assert (m["kind"], m["frames"]) == ("video", 6) and m["failed_frames"] <= 1


@pytest.mark.parametrize("args, message", [
    (["--seq", "{tmp}/missing"], "no such sequence"),
    (["--seq", "07", "--data", "{tmp}"], "no sequence '07' under the data root"),
    (["--seq", "{town}", "--size", "8", "8"], "at least 16x16"),
    (["--seq", "{town}", "--size", "64", "x"], "expected H W"),
    (["--seq", "{town}", "--ransac-px", "0"], "must be positive"),
])
def test_bad_input_is_one_clear_error(args, message, town, tmp_path, capsys):
    args = [a.format(tmp=tmp_path, town=town) for a in args]
    assert main(["baseline", *args, "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("jaxvo baseline: error:") and message in err, err


def test_single_frame_is_an_error(town, tmp_path):
    shutil.copy(open_sequence(town).image_files[0], tmp_path / "000.png")
    with pytest.raises(ValueError, match="at least 2"):
        run_baseline(open_sequence(tmp_path, intrinsics=(100, 100, 50, 50)), BaselineConfig(), out_dir=tmp_path / "o")
