"""`jaxvo demo` end to end on a short unseen sequence, with a micro model (the flow: every row,
table, plot and trajectory; the three online steps compile in seconds), and the shipped model's
identity. The shipped weights themselves run in tests/test_predict.py and tests/test_model_io.py.
"""

import dataclasses
import json
from pathlib import Path

import jax
import numpy as np

from jaxvo import cli, config, model_io, records
from jaxvo.nets import model
from jaxvo.run.demo import shipped_model

BASE = "pretrained:mini_batch8_wide_jitter_online-town_sunny.npz"  # the model the shipped one starts from

# The micro network of tests/adapt/test_online.py (every part, 2-channel layers at 16x32, one
# loss scale), so that its compiled steps are shared through the suite's XLA cache, with the
# shipped model's first-order meta-gradient (the exact one is tested in tests/adapt and tests/meta).
MICRO = dataclasses.replace(
    config.tiny(), name="tiny-micro", meta=dataclasses.replace(config.tiny().meta, first_order=True),
    model=dataclasses.replace(
        config.tiny().model, height=16, width=32, window_len=3, depth_channels=(2, 4), depth_kernels=(3, 3),
        pose_channels=(2, 4), pose_kernels=(3, 3), pose_hidden=4, mask_channels=(2, 4), mask_kernels=(3, 3),
        num_scales=1),
)


def micro_model(path: Path) -> Path:
    """A freshly initialised micro model written as a `.npz` model file."""
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), MICRO.model)
    return model_io.save(path, model_io.Pretrained(MICRO, graphdef, params, stats, 0), records.record(MICRO))


def test_shipped_model_is_the_base_fine_tuned_with_the_loss_at_twice_its_resolution():
    """The shipped file is `configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online.py`:
    the recipe of `configs/mini_batch8_wide_jitter_fullres_ft_online.py` trained to its end
    (jaxvo/pretrained/README.md), the base model's 32x96 networks warm-started from `BASE` and
    trained 1,000 more steps with the loss at 64x192 (`model.input_downsample = 2`), adapting at
    lr = alpha = 0.05 on sliding windows, its output poses refined by direct alignment over three
    pyramid levels (`adapt.refine_levels = 3`) with the near pixels weighted down
    (`adapt.refine_far_weight = 3`), a quadratic correction of the depth's logarithm estimated
    with the pose (`adapt.refine_tilt`, `adapt.refine_tilt_degree = 2`, prior 1e-6) and, on
    KITTI-layout sequences, the vehicle's motion model (`adapt.refine_lateral_zero = "kitti"`),
    the updates' loss pulling the depth's scale toward the frozen network's
    (`adapt.depth_scale_anchor = 0.1`) and, on KITTI-layout sequences, the written poses' pitch
    and roll held to the road plane in their depth (`adapt.ground_attitude = "kitti"`, gain
    0.02): run-time settings only."""
    from jaxvo.config import load_config

    pre = model_io.load(shipped_model())
    configs = Path(__file__).parents[2] / "configs"
    recipe = load_config(str(configs / "mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online.py"))
    trained = load_config(str(configs / "mini_batch8_wide_jitter_fullres_ft_online.py"))
    assert pre.cfg == recipe and pre.step == recipe.train.steps == 1000
    assert dataclasses.replace(recipe, name=trained.name, adapt=trained.adapt) == trained
    assert pre.cfg.adapt.refine_levels == 3 and not pre.cfg.adapt.refine_lateral
    assert pre.cfg.adapt.refine_far_weight == 3.0 and not pre.cfg.adapt.refine_depth_flip
    assert pre.cfg.adapt.refine_tilt and pre.cfg.adapt.refine_tilt_prior == 1e-6
    assert pre.cfg.adapt.refine_tilt_degree == 2 and pre.cfg.adapt.refine_lateral_zero == "kitti"
    assert pre.cfg.adapt.depth_scale_anchor == 0.1 and pre.cfg.loss.depth_scale_anchor == 0.0
    assert pre.cfg.adapt.ground_attitude == "kitti" and pre.cfg.adapt.ground_gain == 0.02
    assert dataclasses.replace(pre.cfg.adapt, refine_levels=0, refine_far_weight=0.0, refine_tilt=False,
                               refine_tilt_degree=1, refine_lateral_zero="off", depth_scale_anchor=0.0,
                               ground_attitude="off") == trained.adapt
    assert pre.cfg.train.init == BASE and model_io.load(BASE).cfg.name == "mini_batch8_wide_jitter_online"
    m = pre.cfg.model
    assert (m.height, m.width, m.input_downsample, m.network_size, m.window_len) == (64, 192, 2, (32, 96), 3)
    assert pre.cfg.adapt.lr == pre.cfg.meta.inner_lr == 0.05 and pre.cfg.adapt.stride == 1
    assert pre.cfg.adapt.optimizer == "sgd" and pre.cfg.train.objective == "naive"


def test_the_base_model_is_the_wide_jitter_recipe_with_its_run_time_rate():
    """The shipped model's base, shipped too (`BASE`), is `configs/mini_batch8_wide_jitter_online.py`,
    trained to its end (jaxvo/pretrained/README.md): the wide-PoseNet, jitter recipe adapting at
    lr = alpha = 0.1 on sliding windows (stride 1). It was the shipped model until 2026-12-22."""
    from jaxvo.config import load_config

    pre = model_io.load(BASE)
    assert pre.cfg.name == "mini_batch8_wide_jitter_online" and pre.step == pre.cfg.train.steps == 2000
    recipe = load_config(str(Path(__file__).parents[2] / "configs" / "mini_batch8_wide_jitter_online.py"))
    # The file was pretrained, and is measured, with the ConvLSTM's scan as a while loop; the
    # recipe now unrolls it (`model.lstm_unroll`, the same function).
    assert not pre.cfg.model.lstm_unroll and recipe.model.lstm_unroll
    assert pre.cfg.model == dataclasses.replace(recipe.model, lstm_unroll=False)
    assert pre.cfg.loss == recipe.loss and pre.cfg.meta == recipe.meta
    assert pre.cfg.adapt == recipe.adapt
    assert dataclasses.replace(pre.cfg.train, seed=0) == dataclasses.replace(recipe.train, seed=0)
    assert (pre.cfg.model.height, pre.cfg.model.width, pre.cfg.model.window_len) == (32, 96, 3)
    assert pre.cfg.train.aug_jitter == 0.4 and pre.cfg.model.pose_channels == (16, 32, 64)
    assert pre.cfg.adapt.lr == pre.cfg.meta.inner_lr == 0.1 and pre.cfg.adapt.optimizer == "sgd"
    assert pre.cfg.adapt.stride == 1 and pre.cfg.adapt.anchor == pre.cfg.adapt.lambda_e == 0.0


def test_demo_runs_the_three_modes(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("JAXVO_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "demo"
    ckpt = micro_model(tmp_path / "micro.npz")
    assert cli.main(["demo", "--ckpt", str(ckpt), "--out", str(out), "--frames", "24", "--seqs", "09",
                     "--baseline-size", "32x96", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "frozen (none)" in text and "naive online" in text and "meta online" in text
    assert "classical (KLT + E, 32x96)" in text  # the baseline row, on the same sequence at 32x96
    doc = json.loads((out / "demo.json").read_text())
    assert [s["online"] for s in doc["summary"]] == ["none", "naive", "meta", "classical"]
    for s in doc["summary"]:
        cell = s["targets"]["town_fog/09"]
        assert np.isfinite(cell["t_err"]["mean"]) and np.isfinite(cell["r_err"]["mean"]) and cell["fps"]["mean"] > 0
        # Depth against the renderer's true depth for the learned rows; none for the classical one.
        assert (0 < cell["abs_rel"]["mean"] < 10) if s["online"] != "classical" else cell["abs_rel"]["n"] == 0
    for r in doc["runs"]:
        assert r["align"] == "scale"
        lines = (out / "runs" / r["dir"].split("/runs/")[1] / "poses_kitti.txt").read_text().splitlines()
        assert len(lines) == 24 and all(len(line.split()) == 12 for line in lines)
    assert (out / "trajectories.png").stat().st_size > 10_000
    assert "| frozen (none) | none |" in (out / "demo.md").read_text()
    assert "town_fog/09 depth abs rel" in text and "per-image median scaling" in text


def _demo_pretrain_calls(monkeypatch, out: Path) -> list:
    """The `(cfg, run_dir)` of the first two pretrainings `jaxvo demo --pretrain --out OUT`
    starts; the demo stops at the second, so nothing is trained."""
    from jaxvo.train import pretrain

    seen = []

    def stop(cfg, run, progress):
        seen.append((cfg, run))
        if len(seen) == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(pretrain, "pretrain", stop)
    try:
        cli.main(["demo", "--pretrain", "--out", str(out), "--no-progress"])
    except KeyboardInterrupt:
        pass
    return seen


def test_demo_pretrain_trains_the_shipped_config(tmp_path, monkeypatch):
    """`jaxvo demo --pretrain` pretrains the shipped model's own recipe (config, data, steps) from
    scratch: first its base's recipe, then the fine-tune from that run."""
    from jaxvo.config import override

    seen = _demo_pretrain_calls(monkeypatch, tmp_path)
    (base, base_run), (cfg, run) = seen
    assert base == model_io.load(BASE).cfg and base_run == tmp_path / "init" / "pretrain"
    assert cfg == override(model_io.load(shipped_model()).cfg, [f"train.init={base_run}"])
    assert run == tmp_path / "pretrain"


def test_demo_rejects_conflicting_flags(capsys):
    assert cli.main(["demo", "--pretrain", "--ckpt", "x.npz"]) == 2
    assert "--ckpt and --pretrain" in capsys.readouterr().err
    assert cli.main(["demo", "--target", "room_handheld"]) == 2


def test_demo_pretrain_of_a_fine_tune_first_pretrains_the_model_it_starts_from(tmp_path, monkeypatch):
    """A shipped recipe that warm-starts from another model (`train.init`) is pretrained from
    scratch as a chain: that model's own recipe, read from its record, into `OUT/init/pretrain`,
    then the fine-tune starting from that run (not from the shipped weights)."""
    from jaxvo.run import demo

    base = micro_model(tmp_path / "base.npz")
    fine_tune = config.override(MICRO, [f"train.init={base}", "model.height=32", "model.width=64"])
    monkeypatch.setattr(demo, "shipped_config", lambda: fine_tune)
    seen = _demo_pretrain_calls(monkeypatch, tmp_path / "demo")
    (first, first_run), (second, second_run) = seen
    assert first == MICRO and first_run == tmp_path / "demo" / "init" / "pretrain"
    assert second == config.override(fine_tune, [f"train.init={first_run}"])
    assert second_run == tmp_path / "demo" / "pretrain"
