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
