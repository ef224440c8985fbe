"""The classical baseline as a row of `jaxvo.run.compare` tables (demo, experiments)."""

from __future__ import annotations

import json

import numpy as np

from jaxvo.run import compare


def test_classical_row_runs_once_per_target_and_tabulates(tmp_path, monkeypatch):
    monkeypatch.setenv("JAXVO_CACHE", str(tmp_path / "cache"))
    target = compare.Target("town_sunny", "09", 10, (32, 96))  # the learned rows' images
    rows = [compare.baseline_row("classical", size=(64, 208), columns=(("online", "-"),))]
    logs = []
    records = compare.run_rows(rows, [target], [0, 1, 2], tmp_path / "runs", progress=False, log=logs.append)
    assert len(records) == 1 and records[0]["seed"] == 0 and records[0]["online"] == compare.CLASSICAL
    rec = records[0]
    m = json.loads((tmp_path / "runs" / "classical" / "s0" / "town_sunny_09" / "metrics.json").read_text())
    assert m["rendered_size"] == [64, 208] and m["resolution"] == "native" and m["frames"] == 10
    assert rec["align"] == "scale" and np.isfinite(rec["t_err"]) and rec["fps"] > 0
    # Read back, not rerun.
    again = compare.run_rows(rows, [target], [0, 1, 2], tmp_path / "runs", progress=False, log=logs.append)
    assert again == records and sum("classical, town_sunny/09" in line for line in logs) == 1
    summary = compare.summarise(rows, records)
    assert summary[0]["online"] == compare.CLASSICAL and summary[0]["targets"]["town_sunny/09"]["t_err"]["n"] == 1
    assert compare.markdown(summary).splitlines()[2].startswith("| classical | - | ")
    _, mpath = compare.write_tables(tmp_path, "t", "A table", summary, records, configs={}, seeds=[0])
    assert "The classical row is `jaxvo baseline`" in mpath.read_text()
    assert compare.plot_rows(tmp_path / "p.png", rows, records, target, 0, title="t").stat().st_size > 1000


def test_demo_rejects_a_bad_baseline_size(capsys):
    from jaxvo import cli

    assert cli.main(["demo", "--baseline-size", "8x8"]) == 2  # checked before anything runs
    assert "at least 16x16" in capsys.readouterr().err
