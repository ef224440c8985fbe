"""Every numeric setting has a range and every choice its values: `--set` and config files get a
one-line error naming the field, its value and what is expected (no silent gradient ascent)."""

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest

from jaxvo import config

BAD = [
    ("adapt.lr=-1", "adapt.lr=-1.0: expected a rate >= 0"),
    ("adapt.weight_decay=-0.1", "adapt.weight_decay=-0.1: expected a decay >= 0"),
    ("adapt.anchor=-1", "adapt.anchor=-1.0: expected a strength >= 0"),
    ("adapt.stride=3", "adapt.stride=3: expected 0 (N - 1, disjoint pairs) or 1..window-1=2"),
    ("adapt.stride=-1", "adapt.stride=-1"),
    ("adapt.optimizer=rmsprop", "adapt.optimizer='rmsprop': expected one of 'sgd', 'adam'"),
    ("adapt.online=fast", "adapt.online='fast': expected one of"),
    ("adapt.gate=loss", "adapt.gate='loss': expected one of 'off', 'update', 'pose'"),
    ("adapt.refine_levels=-1", "adapt.refine_levels=-1: expected an integer >= 0 (0: off)"),
    ("adapt.refine_levels=9", "adapt.refine_levels=9: expected at most as many levels as halve"),
    ("adapt.refine_iters=0", "adapt.refine_iters=0: expected an integer >= 1"),
    ("adapt.refine_distill=-1", "adapt.refine_distill=-1.0: expected a weight >= 0"),
    ("adapt.refine_warp=True", "adapt.refine_distill / refine_warp=(0.0, True): expected off (0 / False) with "
                               "adapt.refine_levels=0"),
    ("adapt.refine_depth_flip=True", "adapt.refine_depth_flip=True: expected False with adapt.refine_levels=0"),
    ("adapt.refine_mirror_pose=True", "adapt.refine_mirror_pose=True: expected False without adapt.refine_depth_flip"),
    ("adapt.refine_far_weight=-1", "adapt.refine_far_weight=-1.0: expected a weight >= 0 (0: off)"),
    ("adapt.refine_lateral_zero=on", "adapt.refine_lateral_zero='on': expected 'off' with adapt.refine_levels=0"),
    ("adapt.refine_lateral_zero=sideways", "adapt.refine_lateral_zero='sideways': expected one of 'off', 'on', 'kitti'"),
    ("adapt.ground_attitude=gravity", "adapt.ground_attitude='gravity': expected one of 'off', 'on', 'kitti'"),
    ("adapt.ground_gain=0", "adapt.ground_gain=0.0: expected a fraction in (0, 1]"),
    ("adapt.ground_gain=1.5", "adapt.ground_gain=1.5: expected a fraction in (0, 1]"),
    ("adapt.refine_tilt_prior=-1", "adapt.refine_tilt_prior=-1.0: expected a weight >= 0"),
    ("adapt.refine_tilt_degree=3", "adapt.refine_tilt_degree=3: expected 1 (a plane) or 2 (a quadratic)"),
    ("adapt.refine_prior_on=d_j", "adapt.refine_prior_on='d_j': expected one of 'all', 'd_i'"),
    ("loss.lambda_p=-1", "loss.lambda_p=-1.0: expected a weight >= 0"),
    ("meta.inner_lr=-1e-4", "meta.inner_lr=-0.0001: expected a rate >= 0"),
    ("meta.beta=1.5", "meta.beta=1.5: expected a rate in [0, 1]"),
    ("meta.beta=-0.1", "meta.beta=-0.1"),
    ("meta.source_momentum=1.0", "meta.source_momentum=1.0: expected a momentum in [0, 1)"),
    ("meta.align=pixel", "meta.align='pixel': expected one of 'window', 'frame'"),
    ("meta.lstm_state=forever", "meta.lstm_state='forever'"),
    ("train.lr=-0.001", "train.lr=-0.001: expected a rate >= 0"),
    ("train.adam_b1=1.0", "train.adam_b1=1.0: expected a momentum in [0, 1)"),
    ("train.adam_b2=-0.5", "train.adam_b2=-0.5"),
    ("train.weight_decay=-1", "train.weight_decay=-1.0"),
    ("train.weight_decay_mode=l1", "train.weight_decay_mode='l1'"),
    ("train.batch_size=0", "train.batch_size=0: expected at least 1 window"),
    ("train.steps=-5", "train.steps=-5"),
    ("train.stride=-2", "train.stride=-2"),
    ("train.lr_halve_every=0", "train.lr_halve_every=0"),
    ("train.objective=fancy", "train.objective='fancy'"),
    ("train.val_every=-1", "train.val_every=-1"),
    ("train.val_frames=2", "train.val_frames=2: expected at least the window of 3 frames"),
    ("model.window_len=1", "model.window_len=1: expected at least 2 frames"),
    ("model.encoder=resnet99", "model.encoder='resnet99': expected one of 'conv'"),
    ("model.height=1", "model.height=1"),
    ("model.depth_kernels=(3, 3)", "model.depth_kernels=(3, 3): expected one kernel size per level"),
    ("model.pose_scale=0.0", "model.pose_scale=0.0"),
    ("model.min_depth=200.0", "model.min_depth=(200.0, 100.0): expected 0 < min_depth < max_depth"),
    ("loss.alpha_s=2.0", "loss.alpha_s=2.0: expected a weight in [0, 1]"),
    ("loss.ssim_window=4", "loss.ssim_window=4: expected an odd size >= 1"),
    ("loss.lambda_r=-0.5", "loss.lambda_r=-0.5"),
    ("loss.l1=max", "loss.l1='max'"),
]


@pytest.mark.parametrize("item,message", BAD, ids=[b[0] for b in BAD])
def test_out_of_range_setting_is_a_one_line_error(item, message):
    with pytest.raises(ValueError) as e:
        config.override(config.tiny(), [item])
    text = str(e.value)
    assert text.startswith("--set: ") and message in text and "\n" not in text


def test_every_preset_is_valid():
    for name, make in config.PRESETS.items():
        assert config.validate(make()) == make(), name


def test_defaults_are_the_papers_readings():
    c = config.paper()
    assert (c.adapt.optimizer, c.meta.align, c.meta.lstm_state, c.loss.l1) == ("sgd", "window", "window", "sum")
    assert config.train_stride(c) == config.adapt_stride(c) == c.model.window_len - 1 == 8
    assert c.meta.inner_lr == c.train.lr == c.adapt.lr == 1e-4
    assert c.model.input_downsample == 1  # the loss at the network's resolution
    m = config.mini()
    assert m.meta.inner_lr == m.train.lr == m.adapt.lr  # the paper's ratio in the CPU preset too


BAD_FILES = [
    ("    c = config.tiny()\n    return dataclasses.replace(c, meta=dataclasses.replace(c.meta, beta=3.0))\n",
     r"bad\.py: meta\.beta=3\.0: expected a rate in \[0, 1\]"),
    ("    return config.variant('tiny', 'bad', ['train.batch_size=0'])\n",  # a variant's assignment
     r"bad\.py: .*train\.batch_size=0: expected at least 1 window"),
]


@pytest.mark.parametrize("body,message", BAD_FILES, ids=["replace", "variant"])
def test_a_config_file_out_of_range_names_the_file(tmp_path, body, message):
    f = tmp_path / "bad.py"
    f.write_text("import dataclasses\nfrom jaxvo import config\n\ndef get_config():\n" + body)
    with pytest.raises(ValueError, match=message):
        config.load_config(str(f))


def test_cli_rejects_gradient_ascent_with_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "jaxvo", "pretrain", "--config", "tiny", "--out", str(tmp_path / "r"),
                        "--set", "adapt.lr=-1", "--no-progress"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1] == "jaxvo pretrain: error: --set: adapt.lr=-1.0: expected a rate >= 0"


def test_booleans_take_the_shell_spelling_and_strings_stay_strings():
    cfg = config.override(config.tiny(), ["model.conv_lstm=false", "model.pose_coords=TRUE", "train.objective=naive"])
    assert cfg.model.conv_lstm is False and cfg.model.pose_coords is True and cfg.train.objective == "naive"
    assert config.override(config.tiny(), ["model.conv_lstm=False"]).model.conv_lstm is False
    with pytest.raises(ValueError, match="model.conv_lstm expects bool, got 'yes'"):
        config.override(config.tiny(), ["model.conv_lstm=yes"])


def test_every_config_file_loads_and_variants_are_their_base_plus_the_change():
    root = Path(__file__).resolve().parents[1] / "configs"
    files = sorted(root.glob("*.py"))
    assert len(files) >= 5
    for f in files:
        cfg = config.load_config(str(f))
        assert cfg.name == f.stem, f
    gc = config.load_config(str(root / "mini_batch8_gc.py"))
    base = config.load_config(str(root / "mini_batch8.py"))
    assert gc == dataclasses.replace(base, name="mini_batch8_gc", loss=dataclasses.replace(base.loss, lambda_gc=0.5))
    assert base.train.batch_size == 8 and base.train.weight_decay == 0.0 and base.train.objective == "naive"
