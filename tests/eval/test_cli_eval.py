"""`jaxvo eval` run in-process through `jaxvo.cli.main`: JSON contract, table, plot, errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from jaxvo.cli import main
from jaxvo.poses import files

from .helpers import REAL, perturb, synthetic_drive

KITTI_GT, KITTI_EST = str(REAL / "KITTI_00_gt.txt"), str(REAL / "KITTI_00_SPTAM.txt")
TUM_GT, TUM_EST = str(REAL / "fr2_desk_groundtruth.txt"), str(REAL / "fr2_desk_ORB.txt")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _json(capsys, argv) -> dict:
    """Runs the CLI with --json and returns the parsed stdout (one JSON object)."""
    assert main(["eval", *argv, "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # exactly one line
    return json.loads(out)


def test_json_kitti_fields_and_reference_values(capsys):
    r = _json(capsys, ["--gt", KITTI_GT, "--est", KITTI_EST, "--align", "none"])
    assert {"t_err", "r_err", "n_segments", "align", "scale", "per_length"} <= r.keys()
    assert r["t_err"] == pytest.approx(1.48697, rel=1e-3)
    assert r["r_err"] == pytest.approx(0.55773, rel=1e-3)
    assert r["n_segments"] == 3283
    assert r["align"] == "none" and r["scale"] == 1.0 and r["format"] == "kitti"


def test_json_tum_fields_and_reference_values(capsys):
    r = _json(capsys, ["--gt", TUM_GT, "--est", TUM_EST, "--align", "6dof"])
    assert {"rpe_trans_rmse", "rpe_rot_rmse", "ate_rmse", "n_pairs", "align",
            "scale"} <= r.keys()
    assert r["rpe_trans_rmse"] == pytest.approx(0.007161, rel=1e-3)
    assert r["rpe_rot_rmse"] == pytest.approx(0.455005, rel=1e-3)
    assert r["ate_rmse"] == pytest.approx(0.008144, rel=1e-3)
    assert r["n_pairs"] == 1998 and r["format"] == "tum"


def test_default_alignment_is_scale_and_reports_the_scale_found(tmp_path, capsys):
    gt = synthetic_drive(150, seed=1)
    est = perturb(gt)
    est[:, :3, 3] *= 0.25  # monocular: arbitrary scale
    g, e = tmp_path / "gt.txt", tmp_path / "est.txt"
    files.write_kitti(g, gt)
    files.write_kitti(e, est)
    r = _json(capsys, ["--gt", str(g), "--est", str(e), "--lengths", "20,40"])
    assert r["align"] == "scale"
    assert r["scale"] == pytest.approx(4.0, rel=0.05)
    assert r["lengths"] == [20.0, 40.0] and r["lengths_standard"] is False


def test_table_output_names_protocol_alignment_and_metrics(capsys):
    assert main(["eval", "--gt", TUM_GT, "--est", TUM_EST]) == 0
    captured = capsys.readouterr()
    assert "RPE trans" in captured.out and "ATE" in captured.out
    assert "align    : scale" in captured.out and "LEGACY" in captured.out
    assert "repeated stamp" in captured.err  # the reader's warning, shown on stderr


def test_plot_writes_png_with_error_curves_for_kitti(tmp_path, capsys):
    out = tmp_path / "plots" / "kitti.png"
    r = _json(capsys, ["--gt", KITTI_GT, "--est", KITTI_EST, "--plot", str(out)])
    assert out.read_bytes()[:8] == PNG_MAGIC
    assert r["plot"] == str(out)


def test_plot_writes_png_for_tum(tmp_path, capsys):
    out = tmp_path / "tum.png"
    assert main(["eval", "--gt", TUM_GT, "--est", TUM_EST, "--plot", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG_MAGIC


def test_plot_several_named_estimates(tmp_path):
    from jaxvo.eval import evaluate
    from jaxvo.eval.plots import plot_evaluation

    gt = synthetic_drive(200, seed=2)
    ests = {name: perturb(gt, seed=k, sigma_t=0.05 * (k + 1))
            for k, name in enumerate(["no adaptation", "naive", "meta"])}
    results = {n: evaluate(gt, e, fmt="kitti", align="scale", lengths=(20, 40, 80))
               for n, e in ests.items()}
    path = plot_evaluation(tmp_path / "three.png", gt, ests, results=results, title="demo")
    assert open(path, "rb").read(8) == PNG_MAGIC


def test_too_short_sequence_gives_null_with_warning(tmp_path, capsys):
    gt = synthetic_drive(40, seed=0)  # about 40 m: no 100 m segment
    g, e = tmp_path / "gt.txt", tmp_path / "est.txt"
    files.write_kitti(g, gt)
    files.write_kitti(e, perturb(gt))
    assert main(["eval", "--gt", str(g), "--est", str(e), "--json"]) == 0
    captured = capsys.readouterr()
    r = json.loads(captured.out)  # strict JSON: NaN is written as null
    assert r["t_err"] is None and r["r_err"] is None and r["n_segments"] == 0
    assert "no segment" in r["warnings"][0] and "no segment" in captured.err


@pytest.mark.parametrize("case,message", [
    ("mismatch", "has 30 poses but the estimate has 29"),
    ("bad_line", "est.txt:2: expected 12 numbers, got 3"),
    ("formats", "looks like kitti but"),
    ("lengths_tum", "--lengths applies to KITTI-format input only"),
    ("missing", "nope.txt"),
])
def test_bad_input_is_one_clear_line_with_exit_code_2(tmp_path, capsys, case, message):
    gt = synthetic_drive(30)
    g, e = tmp_path / "gt.txt", tmp_path / "est.txt"
    files.write_kitti(g, gt)
    argv = ["eval", "--gt", str(g), "--est", str(e)]
    if case == "mismatch":
        files.write_kitti(e, gt[:-1])
    elif case == "bad_line":
        e.write_text(files.kitti_line(gt[0]) + "\n1 2 3\n")
    elif case == "formats":
        files.write_tum(e, np.arange(30.0), gt)
    elif case == "lengths_tum":
        files.write_tum(g, np.arange(30.0), gt)
        files.write_tum(e, np.arange(30.0), gt)
        argv += ["--lengths", "10,20"]
    elif case == "missing":
        argv[-1] = str(tmp_path / "nope.txt")
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("jaxvo eval: error:") and message in err
    assert len(err.splitlines()) == 1


def test_bad_lengths_flag_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["eval", "--gt", KITTI_GT, "--est", KITTI_EST, "--lengths", "10,x"])
    assert info.value.code == 2
    assert "comma-separated lengths" in capsys.readouterr().err


def test_importing_eval_pulls_in_neither_jax_nor_matplotlib():
    code = ("import sys, jaxvo.eval, jaxvo.commands.eval; "
            "print(any(m == 'jax' or m.startswith(('jax.', 'matplotlib')) for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "False"
