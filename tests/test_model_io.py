"""jaxvo.model_io: the one-file model round-trips and rejects files that do not fit; run directories load without the optimiser."""

import json

import jax
import numpy as np
import pytest

from jaxvo import model_io, records
from jaxvo.run.demo import shipped_model

SHIPPED = shipped_model()
# The 32x96 model the shipped one was fine-tuned from (jaxvo/pretrained/README.md), shipped too:
# the rebase tests below read its config, so they stay what they test whatever is shipped.
BASE = "pretrained:mini_batch8_wide_jitter_online-town_sunny.npz"


@pytest.fixture(scope="module")
def pre():
    """A model and its record: the shipped 32x96 base model's weights, relabelled step 7: their
    values do not matter here, and initialising a network eagerly takes a minute on a loaded
    2-core machine."""
    shipped = model_io.load(BASE)
    return shipped._replace(step=7), records.record(shipped.cfg, {"root": "r"})


def test_round_trip(pre, tmp_path):
    model, rec = pre
    path = model_io.save(tmp_path / "m.npz", model, rec)
    assert not list(tmp_path.glob("*.tmp"))
    back = model_io.load(path)
    assert back.step == 7 and back.cfg == model.cfg
    for a, b in zip(jax.tree.leaves((model.params, model.source_stats)), jax.tree.leaves((back.params, back.source_stats))):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert jax.tree.structure(back.params) == jax.tree.structure(model.params)


def test_rebase_keeps_the_weights_and_changes_only_run_time_settings(pre, tmp_path):
    import dataclasses

    model, rec = pre
    src = model_io.save(tmp_path / "m.npz", model, rec)
    assert model.cfg.train.objective == "naive"  # so alpha is a run-time setting too
    cfg = dataclasses.replace(model.cfg, name="faster", adapt=dataclasses.replace(model.cfg.adapt, lr=0.5, stride=1),
                              meta=dataclasses.replace(model.cfg.meta, inner_lr=0.5),
                              model=dataclasses.replace(model.cfg.model, lstm_unroll=not model.cfg.model.lstm_unroll))
    back, back_rec = model_io.load_file(model_io.rebase(src, cfg, tmp_path / "r.npz"))
    assert back.cfg == cfg and back.step == 7 and back_rec["data"] == rec["data"]
    for a, b in zip(jax.tree.leaves((model.params, model.source_stats)), jax.tree.leaves((back.params, back.source_stats))):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    wrong = dataclasses.replace(cfg, loss=dataclasses.replace(cfg.loss, lambda_r=0.5),
                                train=dataclasses.replace(cfg.train, objective="meta"))
    with pytest.raises(ValueError, match=r"m.npz: the new config changes what pretraining read \(loss.lambda_r: 0.001 "
                                         r"\(run\) != 0.5 \(requested\); train.objective: 'naive' \(run\) != 'meta'"):
        model_io.rebase(src, wrong, tmp_path / "w.npz")
    assert not (tmp_path / "w.npz").exists()


def test_rebase_moves_the_loss_size_around_the_same_network_and_says_what_pretraining_saw(pre, tmp_path):
    import dataclasses

    model, rec = pre
    m = model.cfg.model
    src = model_io.save(tmp_path / "m.npz", model, rec)
    big = dataclasses.replace(model.cfg, model=dataclasses.replace(m, height=2 * m.height, width=2 * m.width,
                                                                   input_downsample=2))
    back, back_rec = model_io.load_file(model_io.rebase(src, big, tmp_path / "big.npz"))
    assert back.cfg == big and back.cfg.model.network_size == (m.height, m.width)
    assert back_rec["pretrained_size"] == {"height": m.height, "width": m.width, "input_downsample": 1}
    # rebased again (back to the network's size, say), the file still names the pretraining's size
    _, again = model_io.load_file(model_io.rebase(tmp_path / "big.npz", model.cfg, tmp_path / "again.npz"))
    assert again["pretrained_size"] == back_rec["pretrained_size"]
    other = dataclasses.replace(model.cfg, model=dataclasses.replace(m, height=2 * m.height, width=2 * m.width))
    with pytest.raises(ValueError, match=rf"model.height: {m.height} \(run\) != {2 * m.height} \(requested\)"):
        model_io.rebase(src, other, tmp_path / "w.npz")  # a network of another size: not a run-time change


def test_bad_files_name_the_problem(pre, tmp_path):
    model, rec = pre
    with pytest.raises(FileNotFoundError, match="no such model file"):
        model_io.load_file(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="junk.npz: not a jaxvo model file"):
        model_io.load_file(tmp_path / "junk.npz")
    np.savez(tmp_path / "plain.npz", a=np.zeros(3))
    with pytest.raises(ValueError, match="no __record__"):
        model_io.load_file(tmp_path / "plain.npz")
    path = model_io.save(tmp_path / "m.npz", model, rec)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    key = next(k for k in arrays if k.startswith("params/"))
    np.savez(tmp_path / "shape.npz", **{**arrays, key: np.zeros((1, 2, 3, 4, 5))})
    with pytest.raises(ValueError, match=r"has shape \(1, 2, 3, 4, 5\)"):
        model_io.load_file(tmp_path / "shape.npz")
    np.savez(tmp_path / "less.npz", **{k: v for k, v in arrays.items() if k != key})
    with pytest.raises(ValueError, match="missing array"):
        model_io.load_file(tmp_path / "less.npz")


def _arrays(path) -> dict:
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _with_record(path, arrays: dict, drop=(), **changes):
    """Writes `arrays` to `path` with their `__record__` JSON updated by `changes`, less `drop`."""
    rec = json.loads(arrays[model_io.RECORD].tobytes().decode())
    rec.update(changes)
    for k in drop:
        del rec[k]
    np.savez(path, **{**arrays, model_io.RECORD: np.frombuffer(json.dumps(rec).encode(), np.uint8)})
    return rec


def test_truncated_or_damaged_file_is_one_line_naming_it(pre, tmp_path):
    model, rec = pre
    data = model_io.save(tmp_path / "m.npz", model, rec).read_bytes()
    for name, blob in [("cut.npz", data[: len(data) // 2]), ("tail.npz", data[:-30]),
                       ("crc.npz", data[: len(data) // 3] + bytes(64) + data[len(data) // 3 + 64 :])]:
        (tmp_path / name).write_bytes(blob)
        with pytest.raises(ValueError, match=rf"{name}: not a jaxvo model file, or truncated or damaged") as e:
            model_io.load(tmp_path / name)
        assert "\n" not in str(e.value)
    (tmp_path / "model.bin").write_bytes(data[:100])  # any file is read as a model file, not a run dir
    with pytest.raises(ValueError, match="model.bin: not a jaxvo model file"):
        model_io.load(tmp_path / "model.bin")


def test_file_from_another_config_names_the_mismatch(pre, tmp_path):
    model, rec = pre
    arrays = _arrays(model_io.save(tmp_path / "m.npz", model, rec))
    # The record of a wider network over these arrays: what a file of another config looks like.
    wider = dict(rec["config"], model=dict(rec["config"]["model"], depth_channels=[4, 8, 32]))
    _with_record(tmp_path / "other.npz", arrays, config=wider)
    with pytest.raises(ValueError, match=r"other.npz: .* has shape .* expects .*\(arrays from another config\?\)") as e:
        model_io.load_file(tmp_path / "other.npz")
    assert "\n" not in str(e.value)
    bad = dict(rec["config"], model={**rec["config"]["model"], "no_such_field": 1})
    _with_record(tmp_path / "unknown.npz", arrays, config=bad)
    with pytest.raises(ValueError, match="unknown.npz: config written by jaxvo .* is not readable by jaxvo"):
        model_io.load_file(tmp_path / "unknown.npz")


def test_format_version_newer_is_refused_and_files_without_one_still_load(pre, tmp_path):
    model, rec = pre
    path = model_io.save(tmp_path / "m.npz", model, rec)
    arrays = _arrays(path)
    assert model_io.load_file(path)[1]["format_version"] == model_io.FORMAT_VERSION
    _with_record(tmp_path / "new.npz", arrays, format_version=model_io.FORMAT_VERSION + 1, jaxvo_version="9.9")
    with pytest.raises(ValueError, match=rf"new.npz: model format version {model_io.FORMAT_VERSION + 1} "
                       rf"\(written by jaxvo 9.9\); this jaxvo .* reads versions up to {model_io.FORMAT_VERSION}: upgrade jaxvo"):
        model_io.load_file(tmp_path / "new.npz")
    _with_record(tmp_path / "old.npz", arrays, drop=["format_version"])  # written before the field existed
    back, _ = model_io.load_file(tmp_path / "old.npz")
    assert back.step == 7 and back.cfg == model.cfg
    np.savez(tmp_path / "json.npz", **{**arrays, model_io.RECORD: np.frombuffer(b"{not json", np.uint8)})
    with pytest.raises(ValueError, match=r"json.npz: its __record__ entry is not valid JSON"):
        model_io.load_file(tmp_path / "json.npz")


def test_shipped_models_are_the_current_format_and_load(pre):
    for path in (SHIPPED, model_io.resolve(BASE)):
        rec = json.loads(_arrays(path)[model_io.RECORD].tobytes().decode())
        assert rec["format_version"] == model_io.FORMAT_VERSION
    assert model_io.load(SHIPPED).cfg.train.init == BASE
    assert pre[0].cfg.name == "mini_batch8_wide_jitter_online" and pre[0].cfg.loss.lambda_r == 1e-3  # loaded by the fixture


def test_a_shipped_model_is_found_by_name_from_any_working_directory(tmp_path, monkeypatch):
    """`pretrained:NAME` is the package's file, wherever the process runs (a warm start's
    `train.init` names the shipped model this way); a name not shipped lists the shipped ones."""
    monkeypatch.chdir(tmp_path)
    assert model_io.resolve(f"pretrained:{SHIPPED.name}") == SHIPPED
    assert model_io.resolve("runs/x") == model_io.Path("runs/x")
    by_name, by_path = model_io.load(f"pretrained:{SHIPPED.name}"), model_io.load(SHIPPED)
    assert by_name.cfg == by_path.cfg and by_name.step == by_path.step
    np.testing.assert_array_equal(jax.tree.leaves(by_name.params)[0], jax.tree.leaves(by_path.params)[0])
    with pytest.raises(FileNotFoundError, match=rf"pretrained:nope\.npz: no such model shipped .*{SHIPPED.name}"):
        model_io.load("pretrained:nope.npz")
