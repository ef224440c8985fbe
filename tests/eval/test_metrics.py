"""Metrics against the benchmarks' own numbers, a literal devkit port, and closed forms."""

from __future__ import annotations

import random

import numpy as np
import pytest

from jaxvo.eval import kitti, snippet, tum
from jaxvo.eval.report import evaluate
from jaxvo.eval.trajectory import apply_similarity, identity_similarity
from jaxvo.poses.se3 import inverse

from .helpers import perturb, random_rigid, synthetic_drive

REL = 1e-3  # the devkit computes in float32

# ---------------------------------------------------------------------------------------------
# Reference numbers of the official tools (tests/data/real/README.md).


def test_kitti00_sptam_matches_devkit_reference(kitti00):
    gt, est = kitti00
    r = kitti.kitti_errors(gt, est)
    assert r["t_err"] == pytest.approx(1.48697, rel=REL)
    assert r["r_err"] == pytest.approx(0.55773, rel=REL)
    assert r["n_segments"] == 3283


def test_kitti00_sptam_report_with_align_none_matches_reference(kitti00):
    gt, est = kitti00
    r = evaluate(gt, est, fmt="kitti", align="none")
    assert r["t_err"] == pytest.approx(1.48697, rel=REL)
    assert r["r_err"] == pytest.approx(0.55773, rel=REL)
    assert r["scale"] == 1.0 and r["align"] == "none"
    assert sum(row["n_segments"] for row in r["per_length"]) == 3283


def test_tum_fr2_desk_orb_rpe_matches_evaluate_rpe_reference(fr2desk):
    gt, est = fr2desk
    r = tum.rpe(gt.stamps, gt.poses, est.stamps, est.poses, delta=1.0)
    assert r["rpe_trans_rmse"] == pytest.approx(0.007161, rel=REL)
    assert r["rpe_rot_rmse"] == pytest.approx(0.455005, rel=REL)
    assert r["n_pairs"] == 1998


def test_tum_fr2_desk_orb_ate_matches_evaluate_ate_reference(fr2desk):
    gt, est = fr2desk
    r = evaluate(gt, est, fmt="tum", align="6dof")
    assert r["ate_rmse"] == pytest.approx(0.008144, rel=REL)
    assert r["n_matched"] == 2223
    # RPE is rigid-invariant, so the 6dof alignment leaves it at the reference too.
    assert r["rpe_trans_rmse"] == pytest.approx(0.007161, rel=REL)
    assert r["rpe_rot_rmse"] == pytest.approx(0.455005, rel=REL)


# ---------------------------------------------------------------------------------------------
# The vectorised devkit against a literal port of evaluate_odometry.cpp's loops.


def _devkit_loop(gt, est, lengths, step=10):
    """calcSequenceErrors, line by line (slow; small inputs only)."""
    dist = [0.0]
    for i in range(1, len(gt)):
        dist.append(dist[-1] + float(np.linalg.norm(gt[i, :3, 3] - gt[i - 1, :3, 3])))
    t_errs, r_errs, lens = [], [], []
    for first in range(0, len(gt), step):
        for L in lengths:
            last = -1
            for i in range(first, len(dist)):
                if dist[i] > dist[first] + L:
                    last = i
                    break
            if last == -1:
                continue
            d_gt = np.linalg.inv(gt[first]) @ gt[last]
            d_est = np.linalg.inv(est[first]) @ est[last]
            e = np.linalg.inv(d_est) @ d_gt
            d = 0.5 * (e[0, 0] + e[1, 1] + e[2, 2] - 1.0)
            r_errs.append(np.arccos(max(min(d, 1.0), -1.0)) / L)
            t_errs.append(np.linalg.norm(e[:3, 3]) / L)
            lens.append(L)
    return np.array(t_errs), np.array(r_errs), np.array(lens)


def test_kitti_segments_match_literal_devkit_loop():
    gt = synthetic_drive(500, seed=3)
    est = perturb(gt, seed=4)
    lengths = (10.0, 20.0, 40.0, 80.0, 160.0)
    seg = kitti.kitti_segments(gt, est, lengths)
    t_ref, r_ref, len_ref = _devkit_loop(gt, est, lengths)
    assert len(seg.t_err) == len(t_ref) > 0
    np.testing.assert_array_equal(seg.length, len_ref)
    np.testing.assert_allclose(seg.t_err, t_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(seg.r_err, r_ref, rtol=1e-7, atol=1e-12)


def test_kitti_segment_end_is_strictly_beyond_length():
    # Frames exactly 1 m apart along z: a 3 m segment from 0 ends at frame 4 (dist 4 > 3).
    poses = np.tile(np.eye(4), (10, 1, 1))
    poses[:, 2, 3] = np.arange(10.0)
    seg = kitti.kitti_segments(poses, poses, lengths=(3.0,), step=5)
    np.testing.assert_array_equal(seg.first, [0, 5])
    np.testing.assert_array_equal(seg.last, [4, 9])


def test_kitti_pooled_score_is_mean_over_all_segments():
    a, b = synthetic_drive(300, seed=1), synthetic_drive(200, seed=2)
    pa, pb = perturb(a, seed=5), perturb(b, seed=6, sigma_t=0.2)
    lengths = (10.0, 50.0)
    sa, sb = kitti.kitti_segments(a, pa, lengths), kitti.kitti_segments(b, pb, lengths)
    pooled = kitti.kitti_scores(kitti.concat_segments([sa, sb]), lengths)
    all_t = np.concatenate([sa.t_err, sb.t_err])
    assert pooled["t_err"] == pytest.approx(100 * all_t.mean())
    assert pooled["n_segments"] == len(all_t)
    per_seq_mean = 0.5 * (kitti.kitti_scores(sa, lengths)["t_err"]
                          + kitti.kitti_scores(sb, lengths)["t_err"])
    assert pooled["t_err"] != pytest.approx(per_seq_mean)  # pooling is not a mean of means


# ---------------------------------------------------------------------------------------------
# Properties.


def test_kitti_gt_against_itself_is_zero(kitti00):
    gt, _ = kitti00
    r = kitti.kitti_errors(gt, gt)
    assert r["t_err"] < 1e-9 and r["r_err"] < 1e-4  # arccos near 1 amplifies rounding
    assert r["n_segments"] == 3283


def test_tum_gt_against_itself_is_zero(fr2desk):
    gt, _ = fr2desk
    r = evaluate(gt, gt, fmt="tum", align="none")
    assert r["rpe_trans_rmse"] < 1e-12 and r["rpe_rot_rmse"] < 1e-4
    assert r["ate_rmse"] < 1e-12
    assert r["n_matched"] == len(gt.stamps)


@pytest.mark.parametrize("align", ["none", "6dof"])
def test_kitti_rigid_transform_of_estimate_leaves_errors_unchanged(kitti00, align):
    # A change of world frame, est -> M @ est, cancels in inv(E_first) @ E_last, so t_err and
    # r_err are unchanged with no alignment at all; 6dof undoes M before the metric, so it
    # agrees too. (A right-multiplication, a change of camera frame, does not cancel: it is
    # not a property of the metric.) Scale modes re-anchor at the first frame, so they are
    # world-frame invariant as well: see the next test.
    gt, est = kitti00
    M = random_rigid(np.random.default_rng(0), scale=100.0)
    base = evaluate(gt, est, fmt="kitti", align="none")
    moved = evaluate(gt, M @ est, fmt="kitti", align=align)
    assert moved["t_err"] == pytest.approx(base["t_err"], rel=1e-6)
    assert moved["r_err"] == pytest.approx(base["r_err"], rel=1e-5)


def test_kitti_scale_alignment_is_invariant_to_world_frame_of_estimate(kitti00):
    gt, est = kitti00
    M = random_rigid(np.random.default_rng(1), scale=100.0)
    a = evaluate(gt, est, fmt="kitti", align="scale")
    b = evaluate(gt, M @ est, fmt="kitti", align="scale")
    assert b["scale"] == pytest.approx(a["scale"], rel=1e-9)
    assert b["t_err"] == pytest.approx(a["t_err"], rel=1e-6)


def test_kitti_7dof_equals_scale_7dof_and_6dof_equals_none():
    gt = synthetic_drive(400, seed=7)
    est = perturb(gt, seed=8, sigma_t=0.1)
    est = apply_similarity(est, identity_similarity()._replace(scale=0.3))
    kw = dict(fmt="kitti", lengths=(20.0, 40.0, 80.0))
    r7, rs7 = evaluate(gt, est, align="7dof", **kw), evaluate(gt, est, align="scale_7dof", **kw)
    r6, r0 = evaluate(gt, est, align="6dof", **kw), evaluate(gt, est, align="none", **kw)
    assert r7["t_err"] == pytest.approx(rs7["t_err"], rel=1e-9)
    assert r7["scale"] == pytest.approx(rs7["scale"], rel=1e-9)
    assert r6["t_err"] == pytest.approx(r0["t_err"], rel=1e-9)
    # ATE is not rigid-invariant: 7dof minimises it over all similarities, 6dof over rigid
    # transforms (which include `none`, the identity).
    assert r7["ate_rmse"] < rs7["ate_rmse"]
    assert r6["ate_rmse"] < r0["ate_rmse"]


def test_kitti_uniform_scale_gives_closed_form_error_under_none_and_zero_under_scale(kitti00):
    # P = G with translations scaled by s: inv(dP) @ dG = [I | (1 - s) R_rel^T t_rel], so each
    # segment's t_err is |1 - s| ||t_rel|| / L and r_err is 0.
    gt, _ = kitti00
    s = 0.8
    est = gt.copy()
    est[:, :3, 3] *= s
    seg = kitti.kitti_segments(gt, gt)
    t_rel = (inverse(gt[seg.first]) @ gt[seg.last])[:, :3, 3]
    expected = 100.0 * abs(1 - s) * np.mean(np.linalg.norm(t_rel, axis=1) / seg.length)
    r = evaluate(gt, est, fmt="kitti", align="none")
    # rel 1e-6, not 1e-9: the file's rotations are orthonormal to 6 digits only.
    assert r["t_err"] == pytest.approx(expected, rel=1e-6)
    assert r["r_err"] < 1e-4
    r = evaluate(gt, est, fmt="kitti", align="scale")
    assert r["scale"] == pytest.approx(1 / s, rel=1e-9)
    assert r["t_err"] < 1e-9
    assert r["ate_rmse"] < 1e-3  # m over 3.7 km; the first pose's rotation has 6 digits


def test_tum_uniform_scale_gives_closed_form_rpe_under_none_and_zero_under_scale(fr2desk):
    full, _ = fr2desk
    gt = full._replace(poses=full.poses[::10], stamps=full.stamps[::10])  # < 10,000 pairs
    s = 1.7
    est = gt._replace(poses=gt.poses.copy())
    est.poses[:, :3, 3] *= s
    r = evaluate(gt, est, fmt="tum", align="none")
    # Each pair's error translation is (1 - s) R^T t_rel; recompute its RMSE directly.
    ref = tum.rpe(gt.stamps, gt.poses, gt.stamps, gt.poses)
    assert ref["rpe_trans_rmse"] < 1e-12
    j = tum.nearest_index(gt.stamps, gt.stamps + 1.0)
    i = np.arange(len(j))[j != len(j) - 1]
    j = j[i]
    t_rel = (inverse(gt.poses[j]) @ gt.poses[i])[:, :3, 3]
    expected = abs(1 - s) * np.sqrt(np.mean(np.sum(t_rel ** 2, axis=1)))
    assert r["n_pairs"] == len(i)
    assert r["rpe_trans_rmse"] == pytest.approx(expected, rel=1e-9)
    r = evaluate(gt, est, fmt="tum", align="scale")
    assert r["scale"] == pytest.approx(1 / s, rel=1e-9)
    assert r["rpe_trans_rmse"] < 1e-9 and r["ate_rmse"] < 1e-9


def test_rpe_caps_pairs_with_seeded_sampling():
    n = 300
    stamps = np.arange(n) * 0.01
    gt = synthetic_drive(n, seed=2, speed=0.01)
    est = perturb(gt, seed=3, sigma_t=0.001)
    a = tum.rpe(stamps, gt, stamps, est, max_pairs=50, seed=0)
    b = tum.rpe(stamps, gt, stamps, est, max_pairs=50, seed=0)
    full = tum.rpe(stamps, gt, stamps, est, max_pairs=0)
    assert a["n_pairs"] == 50 and a == b
    assert full["n_pairs"] == n - 101  # pairs (i, i + 100), dropping those ending at n - 1
    # The 50 are evaluate_rpe.py's random.sample of the 199 pairs (i, i + 100), by hand.
    chosen = random.Random(0).sample(range(n - 101), 50)
    err = [inverse(inverse(est[i + 100]) @ est[i]) @ (inverse(gt[i + 100]) @ gt[i]) for i in chosen]
    trans = np.array([np.linalg.norm(e[:3, 3]) for e in err])
    assert a["rpe_trans_rmse"] == pytest.approx(np.sqrt(np.mean(trans**2)), rel=1e-12)
    assert a["rpe_trans_max"] == pytest.approx(trans.max(), rel=1e-12)


def test_rpe_drops_pairs_without_ground_truth_nearby():
    stamps = np.arange(200) * 0.05
    gt = synthetic_drive(200, seed=1, speed=0.05)
    gt_stamps = stamps + 0.013  # off the estimate's stamps, so no distance ties the 0.1 s bound
    keep = (gt_stamps < 3.0) | (gt_stamps > 6.0)  # a 3 s gap in ground truth: kept <= 2.963, >= 6.013
    r = tum.rpe(gt_stamps[keep], gt[keep], stamps, gt)
    all_pairs = tum.rpe(gt_stamps, gt, stamps, gt)
    # Pairs (i, i + 20) for i = 0..178 (1 s at 20 Hz; the pair ending at the last stamp dropped).
    # Ground truth within 2 x 0.05 s covers estimate frames t <= 3.05 (i <= 61) and t >= 5.95
    # (i >= 119): pairs with both ends covered are i = 0..41 and i = 119..178.
    assert all_pairs["n_pairs"] == 179
    assert r["n_pairs"] == 42 + 60


def _sfmlearner_compute_ate(gtruth_xyz, pred_xyz_o):
    """SfMLearner kitti_eval/pose_evaluation_utils.py `compute_ate`, transcribed."""
    offset = gtruth_xyz[0] - pred_xyz_o[0]
    pred_xyz = pred_xyz_o + offset[None, :]
    scale = np.sum(gtruth_xyz * pred_xyz) / np.sum(pred_xyz**2)
    alignment_error = pred_xyz * scale - gtruth_xyz
    rmse = np.sqrt(np.sum(alignment_error**2)) / gtruth_xyz.shape[0]
    return rmse


def _sfmlearner_snippets(gt, est, snippet=5):
    """SfMLearner's eval_pose.py loop: each 5-frame snippet in its first frame's coordinates."""
    errors = []
    for k in range(len(gt) - snippet + 1):
        g = np.stack([(np.linalg.inv(gt[k]) @ gt[k + i])[:3, 3] for i in range(snippet)])
        p = np.stack([(np.linalg.inv(est[k]) @ est[k + i])[:3, 3] for i in range(snippet)])
        errors.append(_sfmlearner_compute_ate(g, p))
    return np.array(errors)


def test_snippet_ate_matches_sfmlearner_compute_ate():
    gt = synthetic_drive(40, seed=6)
    # Noisy, at another scale and in another world frame (snippets are local: no effect).
    est = perturb(gt, seed=7, sigma_t=0.08, sigma_r=0.01)
    est[:, :3, 3] *= 0.37
    est = random_rigid(np.random.default_rng(8)) @ est
    ref = _sfmlearner_snippets(gt, est)
    r = snippet.snippet_ate(gt, est)
    assert r["n_snippets"] == len(ref) == 36
    assert r["ate5_legacy_mean"] == pytest.approx(ref.mean(), rel=1e-9)
    assert r["ate5_legacy_std"] == pytest.approx(ref.std(), rel=1e-9)
    assert r["ate5_legacy_mean"] > 1e-3


def test_snippet_ate_is_scale_free_and_legacy_divides_rmse_by_sqrt5():
    gt = synthetic_drive(60, seed=4)
    est = gt.copy()
    est[:, :3, 3] *= 3.0
    r = snippet.snippet_ate(gt, est)
    assert r["n_snippets"] == 56
    assert r["ate5_legacy_mean"] < 1e-12
    noisy = perturb(gt, seed=5, sigma_t=0.1)
    r = snippet.snippet_ate(gt, noisy)
    assert r["ate5_legacy_mean"] * np.sqrt(5) == pytest.approx(r["ate5_rmse_mean"])
    assert r["ate5_legacy_mean"] > 0


# ---------------------------------------------------------------------------------------------
# Short and mismatched input.


def test_kitti_too_short_gives_labelled_nan_not_zero():
    gt = synthetic_drive(50, seed=0)  # about 50 m < 100 m
    r = evaluate(gt, perturb(gt), fmt="kitti", align="scale")
    assert np.isnan(r["t_err"]) and np.isnan(r["r_err"])
    assert r["n_segments"] == 0
    assert r["warnings"] and "no segment" in r["warnings"][0]
    assert all(np.isnan(row["t_err"]) for row in r["per_length"])


def test_kitti_nonstandard_lengths_are_labelled():
    gt = synthetic_drive(120, seed=0)
    r = evaluate(gt, perturb(gt), fmt="kitti", align="scale", lengths=(10, 20, 40))
    assert r["n_segments"] > 0 and np.isfinite(r["t_err"])
    assert r["lengths_standard"] is False and "NON-STANDARD" in r["protocol"]
    r = evaluate(gt, gt, fmt="kitti", align="none")
    assert r["lengths_standard"] is True and "NON-STANDARD" not in r["protocol"]


def test_kitti_mismatched_lengths_raise():
    gt = synthetic_drive(50)
    with pytest.raises(ValueError, match="50 poses but the estimate has 49"):
        evaluate(gt, gt[:-1], fmt="kitti", align="none")
    with pytest.raises(ValueError, match="equal length"):
        kitti.kitti_errors(gt, gt[:-1])


def test_single_pose_trajectory_raises():
    with pytest.raises(ValueError, match="at least"):
        kitti.kitti_errors(np.eye(4)[None], np.eye(4)[None])


def test_tum_without_overlapping_stamps_raises():
    gt = synthetic_drive(30)
    a = np.arange(30) * 0.1
    with pytest.raises(ValueError, match="right files"):
        evaluate(metrics_traj(a, gt), metrics_traj(a + 100.0, gt), fmt="tum", align="none")


def test_tum_shorter_than_delta_gives_labelled_nan():
    gt = synthetic_drive(30, speed=0.01)
    stamps = np.arange(30) * 0.01  # 0.29 s < 1 s
    r = evaluate(metrics_traj(stamps, gt), metrics_traj(stamps, gt), fmt="tum", align="6dof")
    assert r["n_pairs"] == 0 and np.isnan(r["rpe_trans_rmse"])
    assert r["warnings"] and "no RPE pair" in r["warnings"][0]
    assert r["ate_rmse"] < 1e-12


def metrics_traj(stamps, poses):
    """A `Trajectory` from stamps and poses."""
    from jaxvo.poses.files import Trajectory

    return Trajectory(poses=poses, stamps=stamps)
