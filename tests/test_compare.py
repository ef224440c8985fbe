"""jaxvo.run.compare: reduction over seeds, the Markdown table and the written provenance."""

import json

import numpy as np
import pytest

from jaxvo.run import compare


def test_mean_spread_matches_numpy_and_skips_missing():
    s = compare.mean_spread([1.0, 2.0, None, 4.0, float("nan")])
    assert s["n"] == 3
    np.testing.assert_allclose([s["mean"], s["std"], s["min"], s["max"]],
                               [np.mean([1, 2, 4]), np.std([1, 2, 4], ddof=1), 1, 4])
    assert compare.mean_spread([3.0])["std"] == 0.0
    assert compare.mean_spread([])["mean"] is None


def _records():
    recs = []
    for label, base in (("frozen", 20.0), ("meta", 10.0)):
        for seed in (0, 1, 2):
            for target, kind in (("town_sunny/09", "kitti"), ("room_handheld/00", "tum")):
                r = {"label": label, "seed": seed, "target": target, "kind": kind, "fps": 10.0 + seed,
                     "align": "scale", "protocol": "p"}
                if kind == "kitti":
                    r.update(t_err=base + seed, r_err=base / 2)
                else:
                    r.update(rpe_trans_rmse=base / 100 + seed / 1000, ate_rmse=0.1)
                recs.append(r)
    return recs


def test_summarise_and_markdown():
    rows = [compare.Row("frozen", lambda s: "x", "none", columns=(("online", "-"),)),
            compare.Row("meta", lambda s: "x", "meta", columns=(("online", "meta"),))]
    summary = compare.summarise(rows, _records())
    cell = summary[1]["targets"]["town_sunny/09"]["t_err"]
    assert cell["n"] == 3 and cell["mean"] == pytest.approx(11.0) and cell["std"] == pytest.approx(1.0)
    assert summary[0]["targets"]["room_handheld/00"]["seeds"] == [0, 1, 2]
    md = compare.markdown(summary).splitlines()
    assert md[0] == ("| row | online | town_sunny/09 t_err % | town_sunny/09 r_err °/100m | "
                     "room_handheld/00 RPE m/s | room_handheld/00 ATE m | fps |")
    assert md[3].startswith("| meta | meta | 11.00 ± 1.00 | 5.00 ± 0.00 | 0.1010 ± 0.0010 |")
    assert len(md) == 4


def test_write_tables_records_provenance(tmp_path):
    rows = [compare.Row("meta", lambda s: "x", "meta")]
    recs = [r for r in _records() if r["label"] == "meta"]
    jpath, mpath = compare.write_tables(tmp_path, "t", "A table", compare.summarise(rows, recs), recs,
                                        configs={"m": {"a": 1}}, seeds=[0, 1, 2], notes="note")
    doc = json.loads(jpath.read_text())
    assert doc["seeds"] == [0, 1, 2] and doc["configs"] == {"m": {"a": 1}}
    assert {"jax", "jaxvo", "machine", "device"} <= set(doc["environment"])
    assert doc["command"] and len(doc["runs"]) == 6
    text = mpath.read_text()
    assert "## A table" in text and "alignment: scale" in text and "Command: `" in text and "note" in text


def test_a_finished_run_with_other_settings_is_refused_not_read_back(tmp_path, monkeypatch):
    """A table reads finished runs back from disk; one whose model file has since changed its
    run-time settings would put stale numbers in the table, so it is refused, naming the field."""
    import jax

    from jaxvo import config, model_io, records
    from jaxvo.nets import model

    monkeypatch.setenv("JAXVO_CACHE", str(tmp_path / "cache"))
    cfg = config.micro()
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), cfg.model)
    ckpt = model_io.save(tmp_path / "m.npz", model_io.Pretrained(cfg, graphdef, params, stats, 0), records.record(cfg))
    rows = [compare.Row("frozen", lambda seed: ckpt, "none")]
    target = compare.Target("town_fog", "09", 6, (cfg.model.height, cfg.model.width))
    logs = []
    first = compare.run_rows(rows, [target], [0], tmp_path / "runs", progress=False, log=logs.append)
    again = compare.run_rows(rows, [target], [0], tmp_path / "runs", progress=False, log=logs.append)
    assert again == first and sum("frozen, seed 0" in line for line in logs) == 1  # read back, not rerun
    model_io.rebase(ckpt, config.override(cfg, ["adapt.lr=0.5"]), tmp_path / "m2.npz").replace(ckpt)
    with pytest.raises(ValueError, match=r"metrics.json: a finished run with other settings \(lr: 0.0001 on disk, 0.5 now\)"):
        compare.run_rows(rows, [target], [0], tmp_path / "runs", progress=False, log=logs.append)
