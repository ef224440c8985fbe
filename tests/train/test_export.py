"""jaxvo.train.export: the one-file model round-trips and rejects files that do not fit."""

import jax
import numpy as np
import pytest

from jaxvo import config
from jaxvo.train import checkpoint, export
from jaxvo.train import state as state_lib


@pytest.fixture(scope="module")
def pre():
    cfg = config.tiny()
    graphdef, st = state_lib.create(cfg)
    return checkpoint.Pretrained(cfg, graphdef, st.params, st.source_stats, 7), checkpoint.record(cfg, {"root": "r"})


def test_round_trip(pre, tmp_path):
    model, rec = pre
    path = export.save(tmp_path / "m.npz", model, rec)
    assert not list(tmp_path.glob("*.tmp"))
    back = checkpoint.load_pretrained(path)
    assert back.step == 7 and back.cfg == model.cfg
    for a, b in zip(jax.tree.leaves((model.params, model.source_stats)), jax.tree.leaves((back.params, back.source_stats))):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert jax.tree.structure(back.params) == jax.tree.structure(model.params)


def test_bad_files_name_the_problem(pre, tmp_path):
    model, rec = pre
    with pytest.raises(FileNotFoundError, match="no such model file"):
        export.load(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="junk.npz: not a jaxvo model file"):
        export.load(tmp_path / "junk.npz")
    np.savez(tmp_path / "plain.npz", a=np.zeros(3))
    with pytest.raises(ValueError, match="no __record__"):
        export.load(tmp_path / "plain.npz")
    path = export.save(tmp_path / "m.npz", model, rec)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    key = next(k for k in arrays if k.startswith("params/"))
    np.savez(tmp_path / "shape.npz", **{**arrays, key: np.zeros((1, 2, 3, 4, 5))})
    with pytest.raises(ValueError, match=r"has shape \(1, 2, 3, 4, 5\)"):
        export.load(tmp_path / "shape.npz")
    np.savez(tmp_path / "less.npz", **{k: v for k, v in arrays.items() if k != key})
    with pytest.raises(ValueError, match="missing array"):
        export.load(tmp_path / "less.npz")
