"""Validation while pretraining: the held-aside sequence, its metrics, the log rows and the curve."""

import json

import jax
import numpy as np
import pytest

from jaxvo import config
from jaxvo.data.synth import ensure_dataset
from jaxvo.data import open_sequence
from jaxvo.nets import model
from jaxvo.train import validate

CFG = config.override(config.tiny(), ["train.val_frames=12", "train.val_every=2"])


@pytest.fixture(scope="module")
def seq(tmp_path_factory):
    root = ensure_dataset(validate.VAL_PRESET, seqs=[CFG.train.val_seq], frames=CFG.train.val_frames,
                          size=(CFG.model.height, CFG.model.width), seed=0, root=tmp_path_factory.mktemp("val"),
                          workers=1)
    return open_sequence(CFG.train.val_seq, data_root=root)


def test_the_validation_sequence_is_held_aside():
    from jaxvo.data.synth.presets import SOURCE_SEQS, TARGET_SEQS

    assert CFG.train.val_seq not in SOURCE_SEQS + TARGET_SEQS


def test_validator_gives_vo_and_depth_metrics(seq, tmp_path):
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), CFG.model)
    v = validate.Validator(CFG, graphdef, seq, tmp_path / "val")
    r = v(params, stats)
    assert r["frames"] == CFG.train.val_frames and r["sequence"] == f"town_sunny/{CFG.train.val_seq}"
    for k in ("t_err", "r_err", "ate_rmse", "abs_rel", "rmse", "delta1"):
        assert np.isfinite(r[k]), k
    assert 0 <= r["delta1"] <= 1 and r["abs_rel"] > 0
    # The depth metrics are those of the depths the frozen run predicted: perfect depth (the true
    # depth, scaled) would score 0, and the untrained network does not.
    assert r["abs_rel"] > 0.01
    again = v(params, stats)  # the compiled step is reused and the result is deterministic
    assert again == r


def test_curve_is_drawn_from_the_validation_rows(tmp_path):
    rows = [{"step": 1, "loss": 0.3}, {"step": 2, "val": {"t_err": 30.0, "r_err": 90.0, "abs_rel": 0.5,
                                                          "sequence": "town_sunny/11"}},
            {"step": 3, "loss": 0.2}, {"step": 4, "val": {"t_err": 20.0, "r_err": None, "abs_rel": 0.4}}]
    (tmp_path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows) + '{"step": 5, "va')
    assert [r["step"] for r in validate.read_curve(tmp_path)] == [2, 4]
    path = validate.plot_curve(tmp_path)
    assert path == tmp_path / validate.CURVE_FILE and path.stat().st_size > 5000
    assert validate.plot_curve(tmp_path / "missing") is None


def test_validation_settings_may_change_on_resume():
    from jaxvo import records

    a = records.record(CFG)
    b = records.record(config.override(CFG, ["train.val_every=7", "train.val_frames=30"]))
    assert records.differences(a, b) == []


def test_pretrain_logs_validation_rows_and_draws_the_curve(step, tmp_path):
    """`train.val_every=2` over 4 steps: rows at steps 2 and 4, after the training rows, and the
    curve; the shared compiled step (conftest.py) serves, as validation is a loop-only setting."""
    from jaxvo.train import pretrain

    cfg = config.override(config.tiny(), ["train.objective=naive", "train.checkpoint_every=10", "train.steps=4",
                                          "train.val_every=2", "train.val_frames=12"])
    pretrain.pretrain(cfg, tmp_path / "run", progress=False, step=step)
    rows = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [1, 2, 2, 3, 4, 4]
    assert [r["step"] for r in rows if "val" in r] == [2, 4]
    assert all(np.isfinite(r["val"]["abs_rel"]) for r in rows if "val" in r)
    assert (tmp_path / "run" / validate.CURVE_FILE).stat().st_size > 0
