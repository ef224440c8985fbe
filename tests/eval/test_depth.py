"""jaxvo.eval.depth and `jaxvo eval --depth-gt/--depth-est`: hand-computed metrics, monodepth2's
`compute_errors` as an oracle, scaling properties, depth-file round trips, the CLI end to end,
its errors, and the synthetic renderer's exact depth against itself."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from jaxvo.cli import main
from jaxvo.data import image_io, synth
from jaxvo.eval import depth

PNG_SCALE = {"kitti": 256.0, "tum": 5000.0}


def _monodepth2_compute_errors(gt, pred):
    """Transcribed from monodepth2's evaluate_depth.py (Godard et al., 2019)."""
    thresh = np.maximum((gt / pred), (pred / gt))
    a1 = (thresh < 1.25).mean()
    a2 = (thresh < 1.25 ** 2).mean()
    a3 = (thresh < 1.25 ** 3).mean()
    rmse = (gt - pred) ** 2
    rmse = np.sqrt(rmse.mean())
    rmse_log = (np.log(gt) - np.log(pred)) ** 2
    rmse_log = np.sqrt(rmse_log.mean())
    abs_rel = np.mean(np.abs(gt - pred) / gt)
    sq_rel = np.mean(((gt - pred) ** 2) / gt)
    return abs_rel, sq_rel, rmse, rmse_log, a1, a2, a3


def _monodepth2_evaluate(gt_depths, pred_depths, min_depth=1e-3, max_depth=80.0, median=True):
    """monodepth2's evaluation loop (no Eigen crop, no resize): mask, median ratio, clip, mean."""
    errors = []
    for gt_depth, pred_depth in zip(gt_depths, pred_depths):
        mask = np.logical_and(gt_depth > min_depth, gt_depth < max_depth)
        pred_depth, gt_depth = pred_depth[mask], gt_depth[mask]
        if median:
            pred_depth = pred_depth * (np.median(gt_depth) / np.median(pred_depth))
        pred_depth[pred_depth < min_depth] = min_depth
        pred_depth[pred_depth > max_depth] = max_depth
        errors.append(_monodepth2_compute_errors(gt_depth, pred_depth))
    return np.array(errors).mean(0)


@pytest.fixture(scope="module")
def random_set():
    """Three 24x40 ground-truth maps (with holes and far pixels) and noisy, rescaled estimates."""
    rng = np.random.default_rng(42)
    gts, ests = [], []
    for k in range(3):
        gt = rng.uniform(0.5, 95.0, (24, 40))
        gt[rng.random(gt.shape) < 0.2] = 0.0  # no depth
        gts.append(gt)
        ests.append(np.abs(gt + rng.normal(0, 3.0, gt.shape)) * (0.1 + k) + 0.01)
    return gts, ests


def test_each_metric_by_hand():
    gt = np.array([1.0, 2.0, 4.0, 3.0, 3.8])
    est = np.full(5, 2.0)  # ratios max(gt/est, est/gt): 2, 1, 2, 1.5, 1.9
    r = depth.compute_errors(gt, est)
    assert r["abs_rel"] == pytest.approx((1 / 1 + 0 + 2 / 4 + 1 / 3 + 1.8 / 3.8) / 5)
    assert r["sq_rel"] == pytest.approx((1 / 1 + 0 + 4 / 4 + 1 / 3 + 1.8**2 / 3.8) / 5)
    assert r["rmse"] == pytest.approx(math.sqrt((1 + 0 + 4 + 1 + 1.8**2) / 5))
    logs = [math.log(2), 0, math.log(2), math.log(1.5), math.log(1.9)]
    assert r["rmse_log"] == pytest.approx(math.sqrt(sum(v * v for v in logs) / 5))
    assert r["delta1"] == pytest.approx(1 / 5)  # only the ratio 1 is < 1.25
    assert r["delta2"] == pytest.approx(2 / 5)  # and 1.5 < 1.5625
    assert r["delta3"] == pytest.approx(3 / 5)  # and 1.9 < 1.953125; 2 is not


def test_invalid_pixels_are_ignored_and_the_estimate_is_clipped():
    gt = np.array([[0.0, 2.0, 90.0, 4.0]])  # 0 = no depth, 90 > 80 m cap
    est = np.array([[5.0, 2.0, 1.0, 500.0]])  # 500 is clipped to 80
    r = depth.depth_errors([gt], [est], scaling="none")
    assert r["n_pixels"] == 2
    assert r["abs_rel"] == pytest.approx((0 + 76 / 4) / 2)
    assert r["max_depth"] == 80.0 and r["scaling"] == "none" and r["scale"] == 1.0


@pytest.mark.parametrize("scaling", ["median", "none"])
def test_matches_monodepth2_on_a_fixed_random_set(random_set, scaling):
    gts, ests = random_set
    ours = depth.depth_errors(gts, ests, scaling=scaling)
    ref = _monodepth2_evaluate(gts, ests, median=scaling == "median")
    np.testing.assert_allclose([ours[k] for k in depth.METRICS], ref, rtol=1e-12)


def test_median_scaling_is_invariant_to_the_estimate_scale(random_set):
    gts, ests = random_set
    for scaling in ("median", "global"):
        a = depth.depth_errors(gts, ests, scaling=scaling)
        b = depth.depth_errors(gts, [e * 7 for e in ests], scaling=scaling)
        for k in depth.METRICS:
            assert b[k] == pytest.approx(a[k], rel=1e-9), (scaling, k)
        assert b["scale"] == pytest.approx(a["scale"] / 7)
    # per-image scales differ here (0.1x, 1.1x, 2.1x), so one global scale does worse
    per, glob = depth.depth_errors(gts, ests, scaling="median"), depth.depth_errors(gts, ests, scaling="global")
    assert glob["abs_rel"] > per["abs_rel"] and per["scale_std"] > 0.1 and glob["scale_std"] < 1e-12


def test_global_scale_is_the_ratio_of_pooled_medians(random_set):
    gts, ests = random_set
    r = depth.depth_errors(gts, ests, scaling="global")
    masks = [depth.valid_mask(g) for g in gts]
    g = np.concatenate([x[m] for x, m in zip(gts, masks)])
    e = np.concatenate([x[m] for x, m in zip(ests, masks)])
    assert r["scale"] == pytest.approx(np.median(g) / np.median(e))


@pytest.mark.parametrize("fmt", ["kitti", "tum"])
def test_png_round_trip(tmp_path, fmt):
    rng = np.random.default_rng(0)
    d = rng.uniform(0.2, 9.0, (12, 20)).astype(np.float32)
    d[0, :5] = 0.0
    path = tmp_path / "000000.png"
    image_io.write_depth(path, d, PNG_SCALE[fmt])
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw[3, 4] == round(float(d[3, 4]) * PNG_SCALE[fmt])
    back = depth.read_depth_file(path, fmt)
    np.testing.assert_allclose(back, d, atol=0.5 / PNG_SCALE[fmt] + 1e-6)
    assert (back[0, :5] == 0).all()


def test_npy_depth_shapes(tmp_path):
    d = np.full((6, 8), 3.0, np.float32)
    for shape in [(6, 8), (6, 8, 1), (1, 6, 8)]:
        np.save(tmp_path / "a.npy", d.reshape(shape))
        assert depth.read_depth_file(tmp_path / "a.npy").shape == (6, 8)
    np.save(tmp_path / "a.npy", np.zeros((6, 8, 3)))
    with pytest.raises(ValueError, match=r"a.npy: array of float64 with shape \(6, 8, 3\); expected \(H, W\)"):
        depth.read_depth_file(tmp_path / "a.npy")
    (tmp_path / "b.npy").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="b.npy: not a readable .npy array"):
        depth.read_depth_file(tmp_path / "b.npy")


def _write_set(root, gts, ests, fmt="kitti"):
    (root / "gt").mkdir()
    (root / "est").mkdir()
    for i, (g, e) in enumerate(zip(gts, ests)):
        image_io.write_depth(root / "gt" / f"{i:06d}.png", g, PNG_SCALE[fmt])
        np.save(root / "est" / f"{i:06d}.npy", e.astype(np.float32))
    return str(root / "gt"), str(root / "est")


def _cli(capsys, argv):
    code = main(["eval", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_json_matches_the_library(tmp_path, capsys, random_set):
    gts, ests = random_set
    gt_dir, est_dir = _write_set(tmp_path, [np.minimum(g, 200) for g in gts], ests)
    code, out, _ = _cli(capsys, ["--depth-gt", gt_dir, "--depth-est", est_dir, "--json"])
    assert code == 0 and out.count("\n") == 1
    r = json.loads(out)
    assert r["scaling"] == "median" and "per-image median scaling" in r["protocol"]
    assert r["n_images"] == 3 and r["depth_format"] == "kitti" and r["max_depth"] == 80.0
    ref = depth.depth_errors([depth.read_depth_file(f"{gt_dir}/{i:06d}.png") for i in range(3)],
                             [e.astype(np.float32) for e in ests])
    for k in depth.METRICS:
        assert r[k] == pytest.approx(ref[k], rel=1e-9)
    code, out, _ = _cli(capsys, ["--depth-gt", gt_dir, "--depth-est", est_dir, "--scale", "global",
                                 "--max-depth", "50"])
    assert code == 0
    assert "one global median scale" in out and "0.001..50 m" in out and "abs_rel" in out


def test_cli_tum_convention_and_default_cap(tmp_path, capsys):
    g = np.full((8, 8), 2.0, np.float32)
    g[0] = 12.0  # beyond TUM's 10 m default cap
    gt_dir, est_dir = _write_set(tmp_path, [g], [np.full((8, 8), 4.0)], fmt="tum")
    code, out, _ = _cli(capsys, ["--depth-gt", gt_dir, "--depth-est", est_dir, "--depth-format", "tum",
                                 "--scale", "none", "--json"])
    r = json.loads(out)
    assert code == 0 and r["max_depth"] == 10.0 and r["n_pixels"] == 56
    assert r["abs_rel"] == pytest.approx(1.0) and r["delta3"] == 0.0


def test_cli_bad_input_names_the_file(tmp_path, capsys):
    g = np.full((8, 10), 5.0, np.float32)
    gt_dir, est_dir = _write_set(tmp_path, [g, g], [g, g])
    np.save(f"{est_dir}/000001.npy", np.ones((8, 9), np.float32))
    code, _, err = _cli(capsys, ["--depth-gt", gt_dir, "--depth-est", est_dir])
    assert code == 2 and err.count("\n") == 1
    assert "000001.npy: estimate is 8x9 but ground truth" in err and "is 8x10" in err

    (tmp_path / "est" / "000001.npy").unlink()
    code, _, err = _cli(capsys, ["--depth-gt", gt_dir, "--depth-est", est_dir])
    assert code == 2 and err.count("\n") == 1 and "no estimate for ground truth 000001.png" in err

    cv2.imwrite(f"{gt_dir}/000001.png", np.full((8, 10), 9, np.uint8))  # 8-bit
    np.save(f"{est_dir}/000001.npy", g)
    code, _, err = _cli(capsys, ["--depth-gt", gt_dir, "--depth-est", est_dir])
    assert code == 2 and err.count("\n") == 1
    assert "000001.png: expected a 16-bit single-channel depth PNG, got uint8" in err

    code, _, err = _cli(capsys, ["--depth-gt", gt_dir, "--depth-est", str(tmp_path / "nope")])
    assert code == 2 and "no such estimated depth directory" in err and "nope" in err
    code, _, err = _cli(capsys, ["--depth-gt", gt_dir])
    assert code == 2 and "needs both --depth-gt DIR and --depth-est DIR" in err
    code, _, err = _cli(capsys, ["--depth-gt", gt_dir, "--depth-est", est_dir, "--align", "6dof"])
    assert code == 2 and "--align apply to trajectories" in err
    code, _, err = _cli(capsys, [])
    assert code == 2 and "give --gt and --est" in err


def test_cli_image_without_valid_depth_is_skipped_with_a_warning(tmp_path, capsys):
    g = np.full((4, 4), 5.0, np.float32)
    gt_dir, est_dir = _write_set(tmp_path, [g, np.zeros((4, 4))], [g, g])
    code, out, err = _cli(capsys, ["--depth-gt", gt_dir, "--depth-est", est_dir, "--json"])
    assert code == 0 and json.loads(out)["n_images"] == 1
    assert "000001.npy: no ground-truth depth" in err


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """The renderer's exact depth of 4 town_fog frames, written by `jaxvo synth` as KITTI PNGs."""
    root = tmp_path_factory.mktemp("synth")
    return synth.write_sequence("town_fog", root, "09", frames=4, size=(32, 96), seed=1, workers=1) / "depth_2"


def test_rendered_depth_against_itself_has_zero_error(rendered, capsys):
    for scaling in ("none", "median"):
        code, out, _ = _cli(capsys, ["--depth-gt", str(rendered), "--depth-est", str(rendered),
                                     "--scale", scaling, "--json"])
        r = json.loads(out)
        assert code == 0 and r["n_images"] == 4 and r["n_pixels"] > 1000
        assert r["abs_rel"] == r["sq_rel"] == r["rmse"] == r["rmse_log"] == 0.0, scaling
        assert r["delta1"] == r["delta2"] == r["delta3"] == 1.0


def test_rendered_depth_against_a_perturbed_copy(rendered, tmp_path, capsys):
    rng = np.random.default_rng(5)
    (tmp_path / "est").mkdir()
    for f in sorted(rendered.glob("*.png")):
        d = depth.read_depth_file(f)
        np.save(tmp_path / "est" / f"{f.stem}.npy", d * 3.0 * rng.uniform(0.9, 1.1, d.shape) + (d == 0))
    code, out, _ = _cli(capsys, ["--depth-gt", str(rendered), "--depth-est", str(tmp_path / "est"), "--json"])
    r = json.loads(out)
    assert code == 0 and r["scale"] == pytest.approx(1 / 3, rel=0.02)
    assert 0.02 < r["abs_rel"] < 0.06 and r["delta1"] == 1.0  # |noise| <= 10 %: every ratio < 1.25


class _DepthSeq:
    """A sequence stand-in with true depth: what `DepthScore` reads."""

    name, has_depth = "fake", True

    def __init__(self, gts):
        self.gts = gts

    def load_depth(self, i):
        return self.gts[i]


def test_depth_score_streams_the_same_errors_as_depth_errors(random_set):
    gts, ests = random_set
    score = depth.DepthScore(_DepthSeq(gts))
    for i, est in enumerate(ests):
        score(i, est.astype(np.float32))
    ref = depth.depth_errors(gts, [e.astype(np.float32) for e in ests])
    r = score.result()
    assert r["n_images"] == 3 and r["skipped"] == 0
    for k in depth.METRICS:
        assert r[k] == pytest.approx(ref[k], rel=1e-6), k


def test_depth_score_resizes_to_the_true_depth_and_skips_empty_frames():
    gt = np.full((8, 12), 10.0)
    gt[:, :6] = 20.0
    est = np.array([[2.0, 1.0]], np.float32).repeat(4, 0)[:, [0] * 3 + [1] * 3]  # (4, 6): half scale
    score = depth.DepthScore(_DepthSeq([gt, np.zeros_like(gt)]))
    score(0, est)  # nearest upsampling: 20 m <- 2, 10 m <- 1; median scaling makes it exact
    score(1, est)
    r = score.result()
    assert r["n_images"] == 1 and r["skipped"] == 1 and r["abs_rel"] == pytest.approx(0.0, abs=1e-12)
    assert r["delta1"] == 1.0 and "median" in r["protocol"]
    with pytest.raises(ValueError, match="no true depth"):
        depth.DepthScore(type("S", (), {"name": "x", "has_depth": False})())
