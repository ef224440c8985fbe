"""jaxvo.predict and `jaxvo depth`: windows over a stream, files written, shapes, positive finite
depth, and one-line errors for a missing or unreadable image and a corrupt model file."""

from __future__ import annotations

import json
import types

import cv2
import numpy as np
import pytest

from jaxvo import model_io, predict
from jaxvo.cli import main
from jaxvo.data import image_io, synth
from jaxvo.data.windows import resize_image
from jaxvo.meta.task import initial_state
from jaxvo.run.demo import shipped_model

SHIPPED = shipped_model()


@pytest.fixture(scope="module")
def pre():
    """The shipped model (N = 3; its images are `height x width`, its networks may run smaller:
    `model.input_downsample`)."""
    return model_io.load(SHIPPED)


@pytest.fixture(scope="module")
def frames_dir(tmp_path_factory):
    """Five rendered town_fog frames at 40x120 (not the model's size)."""
    root = tmp_path_factory.mktemp("synth")
    return synth.write_sequence("town_fog", root, "09", frames=5, size=(40, 120), seed=2, workers=1) / "image_2"


@pytest.fixture(scope="module")
def frames(frames_dir):
    return [image_io.read_image(f) for f in sorted(frames_dir.glob("*.png"))]


def _window(pre, images, state=None):
    """The finest disparity of one full window straight from `window_step`, `(N, h, w)`."""
    size = (pre.cfg.model.height, pre.cfg.model.width)
    state = state or initial_state(pre.source_stats, pre.cfg, 1)
    x = np.stack([resize_image(i, size) for i in images])[None]
    disp, state = predict.window_step(pre.params, state, x, graphdef=pre.graphdef,
                                      downsample=pre.cfg.model.input_downsample)
    return np.asarray(disp), state


@pytest.mark.parametrize("count", [1, 2, 3, 4, 5])
def test_one_disparity_per_image_positive_and_finite(pre, frames, count):
    out = list(predict.predict_disparity(pre, frames[:count]))
    assert len(out) == count
    for d in out:
        assert d.shape == (pre.cfg.model.height, pre.cfg.model.width) and d.dtype == np.float32
        assert np.isfinite(d).all() and (d > 0).all()


def test_single_image_is_the_first_of_a_window_of_copies(pre, frames):
    (d,) = predict.predict_disparity(pre, frames[:1])
    ref, _ = _window(pre, [frames[0]] * 3)
    np.testing.assert_array_equal(d, ref[0])


def test_stream_windows_hand_the_state_on(pre, frames):
    # A model whose ConvLSTM state flows from window to window (`meta.lstm_state = "stream"`).
    cfg = types.SimpleNamespace(model=pre.cfg.model, meta=types.SimpleNamespace(lstm_state="stream"))
    out = list(predict.predict_disparity(pre._replace(cfg=cfg), frames))  # windows [0, 3), then [3, 4, 4 repeated]
    first, state = _window(pre, frames[:3])
    second, _ = _window(pre, [frames[3], frames[4], frames[4]], state)
    np.testing.assert_array_equal(np.stack(out), np.concatenate([first, second[:2]]))


def test_per_window_lstm_state_uses_sliding_windows_from_zero(pre, frames):
    # A model trained with the ConvLSTM reset every window (`meta.lstm_state = "window"`, as the
    # shipped one).
    assert pre.cfg.meta.lstm_state == "window"
    cfg = types.SimpleNamespace(model=pre.cfg.model, meta=types.SimpleNamespace(lstm_state="window"))
    out = list(predict.predict_disparity(pre._replace(cfg=cfg), frames))
    assert len(out) == 5
    first, _ = _window(pre, frames[:3])
    np.testing.assert_array_equal(np.stack(out[:3]), first)
    for t in (3, 4):
        np.testing.assert_array_equal(out[t], _window(pre, frames[t - 2 : t + 1])[0][-1])


def test_colorize_is_rgb_uint8():
    c = predict.colorize(np.linspace(0.1, 1, 12 * 16, dtype=np.float32).reshape(12, 16))
    assert c.shape == (12, 16, 3) and c.dtype == np.uint8 and c.min() < 30 and c.max() > 200


def test_cli_directory_writes_depth_and_colour_at_the_image_size(pre, frames_dir, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["depth", "--image", str(frames_dir), "--ckpt", str(SHIPPED), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["images"] == 5 and summary["window_len"] == 3 and summary["model_size"] == [pre.cfg.model.height, pre.cfg.model.width]
    for i in range(5):
        d = np.load(out / f"{i:06d}.npy")
        assert d.shape == (40, 120) and d.dtype == np.float32
        assert np.isfinite(d).all() and (d > 0).all()
        c = cv2.imread(str(out / f"{i:06d}_disp.png"), cv2.IMREAD_UNCHANGED)
        assert c.shape == (40, 120, 3) and c.dtype == np.uint8


def test_cli_single_image_then_eval_reads_its_output(pre, frames_dir, tmp_path, capsys):
    out = tmp_path / "out"
    img = frames_dir / "000002.png"
    assert main(["depth", "--image", str(img), "--ckpt", str(SHIPPED), "--out", str(out)]) == 0
    assert f"1 image(s) at {pre.cfg.model.height}x{pre.cfg.model.width}" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["000002.npy", "000002_disp.png"]
    gt = tmp_path / "gt"
    gt.mkdir()
    (gt / "000002.png").write_bytes((frames_dir.parent / "depth_2" / "000002.png").read_bytes())
    assert main(["eval", "--depth-gt", str(gt), "--depth-est", str(out), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["n_images"] == 1 and 0 < r["abs_rel"] < 1 and r["scaling"] == "median"


def _error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("jaxvo depth: error: ")
    return err


def test_cli_bad_input_is_one_line_naming_the_file(frames_dir, tmp_path, capsys):
    err = _error(capsys, ["depth", "--image", str(tmp_path / "nope.png"), "--ckpt", str(SHIPPED)])
    assert "nope.png" in err and "no such image" in err
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n garbage IEND\xaeB`\x82")
    err = _error(capsys, ["depth", "--image", str(bad), "--ckpt", str(SHIPPED), "--out", str(tmp_path / "o")])
    assert "bad.png: cannot decode image" in err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "empty: no images" in _error(capsys, ["depth", "--image", str(empty), "--ckpt", str(SHIPPED)])
    model = tmp_path / "cut.npz"
    model.write_bytes(SHIPPED.read_bytes()[:5000])
    err = _error(capsys, ["depth", "--image", str(frames_dir / "000000.png"), "--ckpt", str(model)])
    assert "cut.npz: not a jaxvo model file, or truncated or damaged" in err
    err = _error(capsys, ["depth", "--image", str(frames_dir / "000000.png"), "--ckpt", str(tmp_path / "run")])
    assert "run: no such run directory" in err
