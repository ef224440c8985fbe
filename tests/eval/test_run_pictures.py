"""`run_pictures` (trajectory.png, errors.png of a run) on the real KITTI 00 and fr2/desk files,
and the commands' `pictures` step that draws them after `jaxvo adapt` / `jaxvo baseline`.

NumPy and matplotlib (Agg) only: the estimates are read from files, no network runs.
"""

from __future__ import annotations

import struct
from types import SimpleNamespace

import numpy as np
import pytest

from jaxvo.eval import Trajectory, evaluate, rpe, rpe_pairs
from jaxvo.eval.plots import (
    ERRORS_PNG,
    ERRORS_SIZE_PX,
    TRAJECTORY_PNG,
    TRAJECTORY_SIZE_PX,
    run_pictures,
)
from jaxvo.poses import files

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def png_size(path) -> tuple[int, int]:
    """(width, height) in px from a PNG's IHDR chunk."""
    head = open(path, "rb").read(24)
    assert head[:8] == PNG_MAGIC and head[12:16] == b"IHDR", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def kitti_sub(kitti00):
    """Every 5th pose of KITTI 00 (909 poses, still the whole 3.7 km loop)."""
    gt, est = kitti00
    return gt[::5], est[::5]


@pytest.fixture(scope="module")
def tum_sub(fr2desk):
    """fr2/desk with every 3rd ground-truth pose (~70 Hz) and every 2nd ORB-SLAM pose."""
    gt, est = fr2desk
    return Trajectory(gt.poses[::3], gt.stamps[::3]), Trajectory(est.poses[::2], est.stamps[::2])


def _sizes(out):
    return {p.name: (png_size(p), p.stat().st_size) for p in sorted(out.glob("*.png"))}


def test_kitti_writes_both_pictures_at_their_size(kitti_sub, tmp_path):
    gt, est = kitti_sub
    result = evaluate(gt, est, fmt="kitti", align="scale")
    drawn = run_pictures(tmp_path, gt, est, result, "kitti", title="KITTI 00, S-PTAM")
    assert drawn == {"trajectory": str(tmp_path / TRAJECTORY_PNG),
                     "errors": str(tmp_path / ERRORS_PNG), "note": None}
    sizes = _sizes(tmp_path)
    assert sizes[TRAJECTORY_PNG][0] == TRAJECTORY_SIZE_PX == (1200, 500)
    assert sizes[ERRORS_PNG][0] == ERRORS_SIZE_PX == (1200, 450)
    assert all(nbytes > 10_000 for _, nbytes in sizes.values())


def test_kitti_without_result_evaluates_itself(kitti_sub, tmp_path):
    gt, est = kitti_sub
    drawn = run_pictures(tmp_path / "new", gt, est)  # result None, fmt "kitti"; folder created
    assert set(_sizes(tmp_path / "new")) == {TRAJECTORY_PNG, ERRORS_PNG} and drawn["note"] is None


def test_tum_writes_both_pictures_at_their_size(tum_sub, tmp_path):
    gt, est = tum_sub
    result = evaluate(gt, est, fmt="tum", align="scale")
    assert result["n_pairs"] > 500
    drawn = run_pictures(tmp_path, gt, est, result, "tum")
    assert drawn["errors"] == str(tmp_path / ERRORS_PNG) and drawn["note"] is None
    sizes = _sizes(tmp_path)
    assert sizes[TRAJECTORY_PNG][0] == TRAJECTORY_SIZE_PX
    assert sizes[ERRORS_PNG][0] == ERRORS_SIZE_PX
    assert all(nbytes > 10_000 for _, nbytes in sizes.values())


def test_rpe_pairs_are_the_pairs_of_rpe(tum_sub):
    """errors.png's TUM points are the pairs whose RMSE metrics.json reports."""
    gt, est = tum_sub
    pairs = rpe_pairs(gt.stamps, gt.poses, est.stamps, est.poses)
    stats = rpe(gt.stamps, gt.poses, est.stamps, est.poses)
    assert len(pairs.trans) == stats["n_pairs"] > 500
    assert np.sqrt(np.mean(pairs.trans ** 2)) == stats["rpe_trans_rmse"]
    assert np.degrees(np.sqrt(np.mean(pairs.rot ** 2))) == pytest.approx(stats["rpe_rot_rmse"], rel=1e-12)
    assert np.all(est.stamps[pairs.second] - est.stamps[pairs.first] > 0.5)


@pytest.mark.parametrize("fmt", ["kitti", "tum"])
def test_without_ground_truth_only_the_trajectory(kitti_sub, tum_sub, fmt, tmp_path):
    est = kitti_sub[1] if fmt == "kitti" else tum_sub[1]
    drawn = run_pictures(tmp_path, None, est, None, fmt)
    assert drawn["errors"] is None and "no ground truth" in drawn["note"]
    assert list(_sizes(tmp_path)) == [TRAJECTORY_PNG]
    assert png_size(tmp_path / TRAJECTORY_PNG) == TRAJECTORY_SIZE_PX


def test_an_estimate_that_never_moves_is_drawn_alone(kitti_sub, tmp_path):
    gt, _ = kitti_sub
    still = np.repeat(np.eye(4)[None], len(gt), axis=0)  # no scale can align it
    drawn = run_pictures(tmp_path, gt, still, None, "kitti")
    assert drawn["errors"] is None and drawn["note"].startswith("not evaluated")
    assert list(_sizes(tmp_path)) == [TRAJECTORY_PNG]


def test_bad_input_raises():
    with pytest.raises(ValueError, match="unknown format"):
        run_pictures("unused", None, np.repeat(np.eye(4)[None], 3, axis=0), None, "euroc")
    with pytest.raises(ValueError, match="stamps"):
        run_pictures("unused", None, np.repeat(np.eye(4)[None], 3, axis=0), None, "tum")


# --------------------------------------------------------------------------------------------
# The commands' step: read the run's pose files back, draw, never raise.


def _run_dir(tmp_path, poses, stamps):
    out = tmp_path / "run"
    out.mkdir()
    files.write_kitti(out / "poses_kitti.txt", poses)
    files.write_tum(out / "poses_tum.txt", stamps, poses)
    (out / "metrics.json").write_text("{}\n")
    return out


def test_command_pictures_on_a_kitti_run(kitti_sub, tmp_path):
    from jaxvo.commands.adapt import pictures

    gt, est = kitti_sub
    out = _run_dir(tmp_path, est, 0.5 * np.arange(len(est)))
    seq = SimpleNamespace(kind="kitti", gt_format="kitti", gt_poses=gt, stamps=0.5 * np.arange(len(gt)))
    metrics = {"eval": evaluate(gt, est, fmt="kitti", align="scale")}
    line = pictures(seq, out, metrics, title="00: jaxvo adapt, online meta")
    assert line == f"pictures : {out / TRAJECTORY_PNG}, {out / ERRORS_PNG}"
    assert png_size(out / ERRORS_PNG) == ERRORS_SIZE_PX


def test_command_pictures_on_a_tum_run_by_stamp(tum_sub, tmp_path):
    from jaxvo.commands.adapt import pictures

    gt, est = tum_sub
    # The run's ground truth is at the image stamps: the nearest mocap pose of each.
    idx = np.searchsorted(gt.stamps, est.stamps).clip(0, len(gt.stamps) - 1)
    seq = SimpleNamespace(kind="tum", gt_format="tum", gt_poses=gt.poses[idx], stamps=est.stamps)
    out = _run_dir(tmp_path, est.poses, est.stamps)
    line = pictures(seq, out, {})  # no "eval": evaluated from the files
    assert line.endswith(f"{out / ERRORS_PNG}")
    assert png_size(out / TRAJECTORY_PNG) == TRAJECTORY_SIZE_PX


def test_command_pictures_without_ground_truth_says_so(kitti_sub, tmp_path):
    from jaxvo.commands.adapt import pictures

    est = kitti_sub[1]
    out = _run_dir(tmp_path, est, np.arange(len(est), dtype=float))
    line = pictures(SimpleNamespace(kind="video", gt_format="kitti", gt_poses=None, stamps=None), out, {})
    assert line == (f"pictures : {out / TRAJECTORY_PNG} (no ground truth: the estimate alone, "
                    "errors.png not drawn)")
    assert not (out / ERRORS_PNG).exists()


def test_command_pictures_failure_warns_and_keeps_the_results(kitti_sub, tmp_path, capsys):
    from jaxvo.commands.adapt import pictures

    gt, est = kitti_sub
    out = _run_dir(tmp_path, est, np.arange(len(est), dtype=float))
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    (out / "poses_kitti.txt").rename(out / "moved.txt")  # the picture step cannot read it
    line = pictures(SimpleNamespace(kind="kitti", gt_format="kitti", gt_poses=gt, stamps=None), out, {})
    assert line == "pictures : not drawn (see the warning)"
    err = capsys.readouterr().err
    assert err.startswith("warning: pictures not drawn (") and "metrics.json are written" in err
    assert (out / "moved.txt").read_bytes() == before["poses_kitti.txt"]
    assert (out / "metrics.json").read_bytes() == before["metrics.json"]
    assert not list(out.glob("*.png"))
