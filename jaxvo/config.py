"""Frozen, hashable configuration dataclasses: model, loss, meta-learning, data, training.

Every field states its unit and, where the paper gives one, the paper's value (section 5.1).
Configs are static arguments of the jitted steps, so they must stay hashable: tuples, not lists.
Files in `configs/` build a `Config` with `get_config()`; CLI overrides go through `override`.
"""

from __future__ import annotations

import ast
import dataclasses
from typing import Any


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """DepthNet, PoseNet and MaskNet shapes (section 5.1, Fig. 3)."""

    height: int = 128  # px, network input height (paper: 128)
    width: int = 416  # px, network input width (paper: 416)
    window: int = 9  # frames N per window D_i, also the ConvLSTM length (paper: 9)
    # DepthNet encoder, SfMLearner's DispNet: channels and kernel sizes per level; each level is a
    # stride-2 conv then a stride-1 conv, LayerNorm + ReLU after each.
    depth_channels: tuple[int, ...] = (32, 64, 128, 256, 512, 512, 512)
    depth_kernels: tuple[int, ...] = (7, 5, 3, 3, 3, 3, 3)
    # PoseNet encoder (input: I_{t-1}, I_t, D_{t-1}, D_t stacked: 8 channels).
    pose_channels: tuple[int, ...] = (16, 32, 64, 128, 256, 256, 256)
    pose_kernels: tuple[int, ...] = (7, 5, 3, 3, 3, 3, 3)
    pose_hidden: int = 256  # units of the fully connected layer in each pose branch
    # MaskNet encoder (input: I_t, warped I_t, |residual|: 9 channels).
    mask_channels: tuple[int, ...] = (16, 32, 64, 128)
    mask_kernels: tuple[int, ...] = (7, 5, 3, 3)
    num_scales: int = 4  # disparity / mask scales (SfMLearner: 4)
    conv_lstm: bool = True  # ConvLSTM at the deepest encoder level (paper: on)
    lstm_kernel: int = 3  # px, ConvLSTM gate convolution size
    min_depth: float = 0.1  # m, depth = 1 / (disp_min + (disp_max - disp_min) * sigmoid)
    max_depth: float = 100.0  # m
    pose_scale: float = 0.01  # pose head output multiplier (SfMLearner: 0.01)
    norm_eps: float = 1e-5  # epsilon of LayerNorm


@dataclasses.dataclass(frozen=True)
class LossConfig:
    """Self-supervised loss weights (section 4.4)."""

    alpha_s: float = 0.85  # SSIM vs L1 mix (paper: 0.85)
    ssim_window: int = 5  # px, SSIM filter size (paper: 5x5)
    lambda_a: float = 1.0  # appearance loss weight (paper: 1)
    lambda_r: float = 0.5  # edge-aware depth smoothness weight (paper: 0.5)
    lambda_m: float = 0.01  # mask regulariser weight (paper: 0.01)
    use_mask: bool = True  # MaskNet on/off


@dataclasses.dataclass(frozen=True)
class MetaConfig:
    """Online meta-learning (Eq. 3) and feature alignment (section 4.3)."""

    inner_lr: float = 1e-4  # alpha of the inner step theta - alpha * grad (paper: 1e-4)
    first_order: bool = False  # stop the gradient through the inner gradient (first-order MAML)
    feature_align: bool = True  # align LayerNorm statistics over time (paper: on)
    beta: float = 0.5  # F_i = (1 - beta) F_{i-1} + beta F_hat_i during adaptation (paper: 0.5)
    source_momentum: float = 0.99  # EMA momentum when collecting source statistics F_s in training


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Pretraining (section 5.1)."""

    objective: str = "meta"  # "meta" (Eq. 3) or "standard" (plain self-supervised loss)
    lr: float = 1e-4  # outer learning rate (paper: 1e-4)
    lr_halve_every: int = 5000  # steps between halvings of inner and outer rates (paper: 5000)
    adam_b1: float = 0.9  # (paper: 0.9)
    adam_b2: float = 0.99  # (paper: 0.99)
    weight_decay: float = 4e-4  # (paper: 4e-4)
    batch_size: int = 4  # windows per step (paper: 4)
    steps: int = 20000  # (paper: 20,000)
    stride: int = 1  # frames between D_i and D_{i+1}
    checkpoint_every: int = 1000  # steps
    seed: int = 0


@dataclasses.dataclass(frozen=True)
class AdaptConfig:
    """Online adaptation at run time (batch 1, section 5.1)."""

    online: str = "meta"  # "none" (frozen), "naive" (Eq. 2) or "meta" (Eq. 3)
    lr: float = 1e-4  # outer step size at run time
    stride: int = 1  # frames between consecutive windows


@dataclasses.dataclass(frozen=True)
class Config:
    model: ModelConfig = ModelConfig()
    loss: LossConfig = LossConfig()
    meta: MetaConfig = MetaConfig()
    train: TrainConfig = TrainConfig()
    adapt: AdaptConfig = AdaptConfig()
    name: str = "paper"


def override(cfg: Config, assignments: list[str]) -> Config:
    """Applies `section.field=value` overrides (Python literals) with `dataclasses.replace`.

    Raises:
        ValueError: naming the assignment when the section or field does not exist or the
            value has the wrong type.
    """
    for item in assignments:
        key, sep, raw = item.partition("=")
        section, _, field = key.strip().partition(".")
        if not sep or not field:
            raise ValueError(f"--set {item!r}: expected section.field=value, e.g. model.window=5")
        sub = getattr(cfg, section, None)
        if not dataclasses.is_dataclass(sub):
            raise ValueError(f"--set {item!r}: no config section {section!r}")
        fields = {f.name: f for f in dataclasses.fields(sub)}
        if field not in fields:
            raise ValueError(f"--set {item!r}: {section} has no field {field!r} (has: {', '.join(fields)})")
        value = _parse(raw.strip())
        current = getattr(sub, field)
        if isinstance(current, tuple) and isinstance(value, list):
            value = tuple(value)
        if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if type(value) is not type(current):
            raise ValueError(
                f"--set {item!r}: {section}.{field} expects {type(current).__name__}, got {value!r}")
        cfg = dataclasses.replace(cfg, **{section: dataclasses.replace(sub, **{field: value})})
    return cfg


def _parse(raw: str) -> Any:
    try:
        return ast.literal_eval(raw)
    except (ValueError, SyntaxError):
        return raw  # bare strings such as objective=standard


def to_dict(cfg: Config) -> dict:
    """Plain nested dict (JSON-serialisable) of a config."""
    return dataclasses.asdict(cfg)


def from_dict(d: dict) -> Config:
    """Inverse of `to_dict`; lists become tuples."""
    sections = {}
    for f in dataclasses.fields(Config):
        if f.name == "name":
            continue
        cls = type(getattr(Config(), f.name))
        vals = {k: tuple(v) if isinstance(v, list) else v for k, v in d[f.name].items()}
        sections[f.name] = cls(**vals)
    return Config(name=d.get("name", "custom"), **sections)


def paper() -> Config:
    """The paper's settings (section 5.1): 128x416, N = 9, full-width networks. A GPU job."""
    return Config(name="paper")


def cpu() -> Config:
    """A CPU-sized model: 64x208, N = 3, quarter-width networks, 5 encoder levels."""
    return Config(
        name="cpu",
        model=ModelConfig(
            height=64, width=208, window=3,
            depth_channels=(8, 16, 32, 64, 128), depth_kernels=(7, 5, 3, 3, 3),
            pose_channels=(8, 16, 32, 64, 128), pose_kernels=(7, 5, 3, 3, 3), pose_hidden=64,
            mask_channels=(8, 16, 32, 64), mask_kernels=(5, 3, 3, 3), num_scales=4,
        ),
        train=TrainConfig(batch_size=2, steps=2000, checkpoint_every=200),
    )


def tiny() -> Config:
    """The smallest end-to-end config (32x96, N = 3): smoke tests, seconds per compile."""
    return Config(
        name="tiny",
        model=ModelConfig(
            height=32, width=96, window=3,
            depth_channels=(4, 8, 16), depth_kernels=(3, 3, 3),
            pose_channels=(4, 8, 16), pose_kernels=(3, 3, 3), pose_hidden=16,
            mask_channels=(4, 8), mask_kernels=(3, 3), num_scales=2,
        ),
        train=TrainConfig(batch_size=2, steps=40, checkpoint_every=20),
    )


def mini() -> Config:
    """The miniature experiments' config (`jaxvo demo`, `experiments/`): the `tiny` network with
    a short CPU schedule: 2,000 steps at lr 1e-3 halved every 1,000, first-order meta-gradient."""
    t = tiny()
    return dataclasses.replace(
        t, name="mini",
        meta=dataclasses.replace(t.meta, first_order=True),
        train=dataclasses.replace(t.train, steps=2000, lr=1e-3, lr_halve_every=1000, checkpoint_every=500),
    )


PRESETS = {"paper": paper, "cpu": cpu, "tiny": tiny, "mini": mini}


def load_config(spec: str) -> Config:
    """A config by preset name (`paper`, `cpu`, `tiny`) or from a `configs/NAME.py` file.

    A file must define `get_config() -> Config`.
    """
    import importlib.util
    import os

    if spec in PRESETS:
        return PRESETS[spec]()
    if not os.path.isfile(spec):
        raise ValueError(f"--config {spec!r}: not a preset ({', '.join(PRESETS)}) and no such file")
    module_spec = importlib.util.spec_from_file_location("_jaxvo_config", spec)
    module = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(module)
    if not hasattr(module, "get_config"):
        raise ValueError(f"{spec}: a config file must define get_config() -> jaxvo.config.Config")
    cfg = module.get_config()
    if not isinstance(cfg, Config):
        raise ValueError(f"{spec}: get_config() returned {type(cfg).__name__}, expected jaxvo.config.Config")
    return cfg
