"""Pretraining on the tiny config: loss goes down, resume == uninterrupted, checkpoints, guards.

All runs use the standard objective (the cheapest step to compile) and share one compiled
step through a session-scoped (conftest.py), trace-counting jit: every run below goes through it, so the
trace-once property is checked across fresh runs, resumption and a changed `train.steps`.
"""

from __future__ import annotations

import json
import os

import chex
import jax
import numpy as np
import orbax.checkpoint as ocp
import pytest

from jaxvo import cli, model_io, records
from jaxvo.config import from_dict, load_config, override, tiny, to_dict, train_stride
from jaxvo.train import checkpoint, parallel, pretrain
from jaxvo.train import state as state_lib

STEPS, HALF = 30, 20  # STEPS and SET as the shared `full_run` (conftest.py)
SET = ["train.objective=naive", "train.checkpoint_every=10"]


def _cfg(steps, extra=()):
    return override(tiny(), SET + [f"train.steps={steps}", *extra])


@pytest.fixture(scope="module")
def runs(tmp_path_factory, step, full_run):
    """`full`: 30 steps at once (shared, conftest.py); `resumed`: 20 steps, then resumed to 30."""
    root = tmp_path_factory.mktemp("runs")
    full, final = full_run
    resumed = root / "resumed"
    pretrain.pretrain(_cfg(HALF), resumed, progress=False, step=step)
    again = pretrain.pretrain(_cfg(STEPS), resumed, progress=False, step=step)
    return {"full": full, "resumed": resumed, "final": jax.device_get(final), "again": jax.device_get(again)}


def _rows(run_dir):
    return [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]


def test_loss_decreases_over_thirty_steps(runs):
    loss = np.array([r["loss"] for r in _rows(runs["full"])])
    assert len(loss) == STEPS and np.all(np.isfinite(loss))
    assert loss[-8:].mean() < 0.9 * loss[:8].mean(), loss


def test_resumed_run_matches_uninterrupted_run(runs):
    a, b = runs["final"], runs["again"]
    assert int(a.step) == int(b.step) == STEPS
    chex.assert_trees_all_close(a.params, b.params, rtol=1e-4, atol=1e-6)
    chex.assert_trees_all_close(a.opt_state, b.opt_state, rtol=1e-4, atol=1e-7)
    chex.assert_trees_all_close(a.source_stats, b.source_stats, rtol=1e-4, atol=1e-6)
    assert [r["step"] for r in _rows(runs["resumed"])] == list(range(1, STEPS + 1))
    # The data order resumed too: the resumed run's losses are the uninterrupted run's.
    np.testing.assert_allclose([r["loss"] for r in _rows(runs["resumed"])],
                               [r["loss"] for r in _rows(runs["full"])], rtol=1e-4)


def test_step_rows_record_the_data_wait_that_the_throughput_benchmark_reads(runs):
    import importlib.util
    import sys
    from pathlib import Path

    rows = _rows(runs["full"])
    assert all(0.0 <= r["data_wait_s"] < 60.0 for r in rows)
    bench = Path(__file__).resolve().parents[2] / "benchmarks"
    sys.path.insert(0, str(bench))
    spec = importlib.util.spec_from_file_location("bench_pretrain_throughput", bench / "pretrain_throughput.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    s = module.summarise(rows, warmup=5, frames_per_step=2 * 4)
    assert s["steps_timed"] == STEPS - 6 and 0.0 <= s["idle_fraction"] < 1.0 and s["steps_per_s"] > 0
    assert s["frames_per_s"] == pytest.approx(8 * s["steps_per_s"])


def test_checkpoint_holds_state_and_config(runs):
    run = runs["full"]
    steps = sorted(int(p.name) for p in run.iterdir() if p.name.isdigit())
    assert steps == [10, 20, 30]
    assert not [p for p in run.iterdir() if "tmp" in p.name]
    mngr = checkpoint.manager(run, create=False)
    raw = mngr.restore(30, args=ocp.args.Composite(state=ocp.args.StandardRestore(), config=ocp.args.JsonRestore()))
    mngr.close()
    assert set(raw["state"]) == {"params", "opt_state", "source_stats", "step", "key"}
    assert int(raw["state"]["step"]) == STEPS
    rec = raw["config"]
    assert rec["jaxvo_version"] and from_dict(rec["config"]) == _cfg(STEPS)
    assert json.loads((run / "config.json").read_text()) == rec
    # Collected F_s moved away from the initial (0, 1) statistics.
    means = np.array([v["mean"] if isinstance(v, dict) else v[0] for v in raw["state"]["source_stats"].values()])
    assert np.any(np.abs(means) > 1e-3)


def test_load_pretrained_returns_latest_and_ignores_uncommitted(runs):
    run = runs["full"]
    (run / "40.orbax-checkpoint-tmp-1234").mkdir()  # a save killed before its rename
    try:
        pre = model_io.load(run)
    finally:
        os.rmdir(run / "40.orbax-checkpoint-tmp-1234")
    assert pre.step == STEPS and pre.cfg == _cfg(STEPS)
    chex.assert_trees_all_close(pre.params, runs["final"].params)
    chex.assert_trees_all_equal_structs(pre.source_stats, runs["final"].source_stats)
    assert jax.tree.structure(pre.params) == jax.tree.structure(state_lib.create(pre.cfg)[1].params)


def test_load_pretrained_errors_name_the_directory(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing"):
        model_io.load(tmp_path / "missing")
    with pytest.raises(FileNotFoundError, match=str(tmp_path)):
        model_io.load(tmp_path)


def test_config_mismatch_is_an_error_naming_the_fields(runs, capsys):
    with pytest.raises(ValueError, match=r"train\.lr.*model\.window|model\.window.*train\.lr"):
        pretrain.pretrain(_cfg(STEPS, ["train.lr=0.5", "model.window_len=4"]), runs["full"], progress=False)
    # Through the CLI: exit 2 and one line; a finished run with more --steps is not a mismatch.
    code = cli.main(["pretrain", "--config", "tiny", "--set", "train.objective=naive",
                     "--set", "train.lr=0.5", "--out", str(runs["full"]), "--no-progress"])
    assert code == 2 and "train.lr" in capsys.readouterr().err
    code = cli.main(["pretrain", "--config", "tiny", *sum([["--set", s] for s in SET], []),
                     "--out", str(runs["full"]), "--steps", str(STEPS), "--no-progress"])
    assert code == 0 and f"step {STEPS} of {STEPS}" in capsys.readouterr().out


def test_non_finite_batch_skips_the_update(runs, step):
    cfg = _cfg(STEPS)
    graphdef, target = state_lib.abstract(cfg)
    mesh = parallel.make_mesh()
    mngr = checkpoint.manager(runs["full"], create=False)
    state = checkpoint.restore(mngr, target, sharding=parallel.replicated(mesh))
    mngr.close()
    before = jax.device_get(state)
    n = cfg.model.window_len + train_stride(cfg)
    images = np.full((cfg.train.batch_size, n, cfg.model.height, cfg.model.width, 3), 0.5, np.float32)
    images[0, 1, 3, 4] = np.nan
    K = np.tile(np.array([[50.0, 0, 48], [0, 50, 16], [0, 0, 1]], np.float32), (cfg.train.batch_size, 1, 1))
    batch = parallel.shard_batch({"images": images, "K": K}, mesh)
    state, metrics = step(state, batch, cfg=pretrain.step_config(cfg), graphdef=graphdef)
    assert int(metrics["skipped"]) == 1 and not np.isfinite(float(metrics["loss"]))
    assert int(state.step) == STEPS + 1
    chex.assert_trees_all_equal(jax.device_get(state.params), before.params)
    chex.assert_trees_all_equal(jax.device_get(state.source_stats), before.source_stats)
    chex.assert_trees_all_equal(jax.device_get(state.opt_state), before.opt_state)


def test_record_roundtrip_and_differences():
    a = records.record(_cfg(5), {"root": "x", "seqs": ["00"]})
    b = records.record(_cfg(50, ["train.checkpoint_every=7"]), {"root": "x", "seqs": ["00"]})
    assert records.differences(a, b) == []  # steps / checkpoint_every may change on resume
    c = records.record(_cfg(5, ["meta.first_order=True"]), {"root": "x", "seqs": ["00", "01"]})
    diff = records.differences(a, c)
    assert any(d.startswith("meta.first_order") for d in diff) and any(d.startswith("data.seqs") for d in diff)
    assert from_dict(json.loads(json.dumps(to_dict(_cfg(5))))) == _cfg(5)


def test_a_rendered_dataset_is_the_same_data_by_name_or_by_cache_path():
    """A run that rendered its data (`synth:<key>`) resumes when a script hands it the cache
    directory of the same key (experiments/zoo.py), and the other way round; another key or a
    real dataset root still differs."""
    key = "town_sunny-seed0-32x96-n200-r1"
    rec = lambda root: records.record(_cfg(5), {"root": root, "seqs": ["00"]})  # noqa: E731
    assert records.differences(rec(f"synth:{key}"), rec(f"/root/.cache/jaxvo/synth/{key}")) == []
    assert records.differences(rec(f"/elsewhere/cache/{key}"), rec(f"synth:{key}")) == []
    (diff,) = records.differences(rec(f"synth:{key}"), rec("/root/.cache/jaxvo/synth/town_sunny-seed1-32x96-n200-r1"))
    assert diff.startswith("data.root: 'synth:town_sunny-seed0")
    assert records.differences(rec("/data/kitti"), rec("/data/kitti2")) != []
    assert records.data_root_key("/data/kitti") == "/data/kitti"


def test_a_run_recorded_before_a_new_field_existed_still_matches():
    new = records.record(_cfg(5), {"root": "x", "seqs": ["00"]})
    old = json.loads(json.dumps(new))
    del old["config"]["model"]["norm_eps"]  # as if written before the field was added (default value)
    assert records.differences(old, new) == []
    changed = records.record(_cfg(5, ["model.norm_eps=0.1"]), {"root": "x", "seqs": ["00"]})
    assert [d.split(":")[0] for d in records.differences(old, changed)] == ["model.norm_eps"]


def test_a_record_made_before_the_fidelity_settings_keeps_its_readings():
    """Records without `meta.align` / `loss.l1` / ... were made under the old behaviour: they read
    back with it (config.LEGACY), so such a run does not resume under the new defaults."""
    new = records.record(_cfg(5), {"root": "x", "seqs": ["00"]})
    old = json.loads(json.dumps(new))
    for section, field in (("meta", "align"), ("meta", "lstm_state"), ("loss", "l1"), ("adapt", "optimizer")):
        del old["config"][section][field]
    cfg = from_dict(old["config"])
    assert (cfg.meta.align, cfg.meta.lstm_state, cfg.loss.l1, cfg.adapt.optimizer) == ("frame", "stream", "mean", "adam")
    fields = sorted(d.split(":")[0] for d in records.differences(old, new))
    assert fields == ["adapt.optimizer", "loss.l1", "meta.align", "meta.lstm_state"]


def test_data_config_is_what_pretraining_renders_and_not_what_a_resume_compares(monkeypatch):
    """`cfg.data` replaces the old per-preset-name switch: `source_sequences` renders exactly
    its preset, sequences, frames and seed. A record written before the section existed reads
    back with its defaults, and the section is not compared on resume (the record's `data`,
    root and sequences, is)."""
    calls = []
    monkeypatch.setattr("jaxvo.data.synth.ensure_dataset", lambda preset, **kw: calls.append((preset, kw)) or "/r")
    monkeypatch.setattr("jaxvo.data.open_sequence", lambda s, data_root: (s, data_root))
    for cfg, seqs, frames in ((tiny(), ["00", "01"], 40), (override(tiny(), ["data.source_frames=0"]), ["00", "01"], None),
                              (load_config("mini"), [f"{i:02d}" for i in range(9)], 200)):
        calls.clear()
        seq_list, rec = pretrain.source_sequences(cfg)
        (preset, kw), = calls
        assert preset == cfg.data.source == "town_sunny" and kw["seqs"] == seqs and kw["frames"] == frames
        assert kw["seed"] == 0 and kw["size"] == (cfg.model.height, cfg.model.width) and rec["seqs"] == seqs
    new = records.record(_cfg(5), {"root": "x", "seqs": ["00"]})
    old = json.loads(json.dumps(new))
    del old["config"]["data"]
    assert from_dict(old["config"]).data == type(tiny().data)()
    assert records.differences(old, new) == []
    other = records.record(_cfg(5, ["data.target_frames=500"]), {"root": "x", "seqs": ["00"]})
    assert records.differences(new, other) == []


def test_augmented_run_resumes_exactly(runs, step, tmp_path):
    """With jitter, flips, time reversal and the camera effects on, a run cut at step 4 and resumed ends where the
    uninterrupted run ends (the draws are seeded per batch), and it trained on other windows
    than the plain run (the losses differ). The step is the shared one: augmentation is host-side."""
    aug = ["train.aug_jitter=0.2", "train.aug_flip=0.5", "train.aug_reverse=0.5", "train.aug_colour=0.2",
           "train.aug_drift=0.02", "train.aug_noise=0.02"]
    a = pretrain.pretrain(_cfg(8, aug), tmp_path / "a", progress=False, step=step)
    pretrain.pretrain(_cfg(4, aug), tmp_path / "b", progress=False, step=step)
    b = pretrain.pretrain(_cfg(8, aug), tmp_path / "b", progress=False, step=step)
    chex.assert_trees_all_close(jax.device_get(a.params), jax.device_get(b.params), rtol=1e-4, atol=1e-6)
    la = [r["loss"] for r in _rows(tmp_path / "a")]
    assert la == [r["loss"] for r in _rows(tmp_path / "b")]
    assert la != [r["loss"] for r in _rows(runs["full"])][:8]


def test_epipolar_run_trains_on_matched_batches_and_resumes_exactly(tmp_path):
    """`loss.lambda_e > 0`: the batches carry the pairs' correspondences (computed on the host
    after augmentation), the loss includes the term, and a run cut at step 3 and resumed ends
    where the uninterrupted run ends."""
    extra = ["loss.lambda_e=1.0", "loss.epipolar_matches=16", "train.aug_flip=0.5"]
    a = pretrain.pretrain(_cfg(6, extra), tmp_path / "a", progress=False)
    pretrain.pretrain(_cfg(3, extra), tmp_path / "b", progress=False)
    b = pretrain.pretrain(_cfg(6, extra), tmp_path / "b", progress=False)
    chex.assert_trees_all_close(jax.device_get(a.params), jax.device_get(b.params), rtol=1e-4, atol=1e-6)
    la = [r["loss"] for r in _rows(tmp_path / "a")]
    assert la == [r["loss"] for r in _rows(tmp_path / "b")] and np.all(np.isfinite(la))


def test_warm_start_takes_the_models_weights_and_then_resumes_from_its_own_checkpoint(runs, step, tmp_path,
                                                                                      capsys):
    """`train.init`: a fresh run starts from the 30-step run's parameters and `F_s` (with fresh
    optimizer moments), so its first loss is that of the trained model, not of the seed's; the
    record keeps the field, and a resumed warm-started run restores its own checkpoint."""
    warm = pretrain.pretrain(_cfg(0, [f"train.init={runs['full']}"]), tmp_path / "zero", progress=False, step=step)
    final = runs["final"]
    chex.assert_trees_all_close(jax.device_get(warm.params), final.params)
    chex.assert_trees_all_close(jax.device_get(warm.source_stats), final.source_stats)
    assert int(warm.step) == 0
    assert all(not np.any(m) for m in jax.tree.leaves(jax.device_get(warm.opt_state)) if np.ndim(m) > 0)

    extra = [f"train.init={runs['full']}"]
    a = pretrain.pretrain(_cfg(4, extra), tmp_path / "a", progress=False, step=step)
    pretrain.pretrain(_cfg(2, extra), tmp_path / "b", progress=False, step=step)
    b = pretrain.pretrain(_cfg(4, extra), tmp_path / "b", progress=False, step=step)
    chex.assert_trees_all_close(jax.device_get(a.params), jax.device_get(b.params), rtol=1e-4, atol=1e-6)
    fresh, warmed = _rows(runs["full"]), _rows(tmp_path / "a")
    assert warmed[0]["loss"] < 0.9 * fresh[0]["loss"], (warmed[0], fresh[0])
    assert json.loads((tmp_path / "a" / "config.json").read_text())["config"]["train"]["init"] == str(runs["full"])
    # Through the CLI, `--init` is `train.init`.
    code = cli.main(["pretrain", "--config", "tiny", *sum([["--set", s] for s in SET], []), "--steps", "0",
                     "--init", str(runs["full"]), "--out", str(tmp_path / "cli"), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    assert json.loads((tmp_path / "cli" / "config.json").read_text())["config"]["train"]["init"] == str(runs["full"])


def test_warm_start_at_another_resolution_and_its_errors(runs, tmp_path):
    """The weights do not depend on the resolution, so the 32x96 run warm-starts a 64x192
    state; a network of other channels is an error naming the parameter, a missing path names
    the field."""
    cfg = _cfg(0, ["model.height=64", "model.width=192"])
    state = state_lib.warm_start(state_lib.create(cfg)[1], runs["full"])
    chex.assert_trees_all_close(state.params, runs["final"].params)
    other = _cfg(0, ["model.pose_channels=(4,8,32)"])
    with pytest.raises(ValueError, match=r"train\.init=.*params.*shape.*expect"):
        state_lib.warm_start(state_lib.create(other)[1], runs["full"])
    with pytest.raises(FileNotFoundError, match=r"train\.init=.*nowhere.*no such"):
        state_lib.warm_start(state_lib.create(cfg)[1], tmp_path / "nowhere")
