"""Frozen, hashable configuration dataclasses: model, loss, meta-learning, data, training.

Every field states its unit and, where the paper gives one, the paper's value (section 5.1).
Configs are static arguments of the jitted steps, so they must stay hashable: tuples, not lists.
Files in `configs/` build a `Config` with `get_config()`; CLI overrides go through `override`.
"""

from __future__ import annotations

import ast
import dataclasses
from typing import Any

from jaxvo.modes import GATES, OBJECTIVES, ONLINE_MODES, OPTIMIZERS, REMAT


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """DepthNet, PoseNet and MaskNet shapes (section 5.1, Fig. 3)."""

    height: int = 128  # px, network input height (paper: 128)
    width: int = 416  # px, network input width (paper: 416)
    window_len: int = 9  # N: frames per window D_i, also the ConvLSTM length (paper: 9)
    # DepthNet encoder, SfMLearner's DispNet: channels and kernel sizes per level; each level is a
    # stride-2 conv then a stride-1 conv, LayerNorm + ReLU after each.
    depth_channels: tuple[int, ...] = (32, 64, 128, 256, 512, 512, 512)
    depth_kernels: tuple[int, ...] = (7, 5, 3, 3, 3, 3, 3)
    # PoseNet encoder (input: I_{t-1}, I_t, D_{t-1}, D_t stacked: 8 channels).
    pose_channels: tuple[int, ...] = (16, 32, 64, 128, 256, 256, 256)
    pose_kernels: tuple[int, ...] = (7, 5, 3, 3, 3, 3, 3)
    pose_hidden: int = 256  # units of the fully connected layer in each pose branch
    # CoordConv (Liu et al. 2018), not the paper's: two more PoseNet input channels, each pixel's
    # normalised column and row in [-1, 1], so that the pooled features can tell where a flow is
    # (forward motion is a radial flow, which global average pooling of a shallow encoder cancels).
    pose_coords: bool = False
    # MaskNet encoder (input: I_t, warped I_t, |residual|: 9 channels).
    mask_channels: tuple[int, ...] = (16, 32, 64, 128)
    mask_kernels: tuple[int, ...] = (7, 5, 3, 3)
    num_scales: int = 4  # disparity / mask scales (SfMLearner: 4)
    # Encoder backbone: a module of jaxvo/nets/encoders/ ("conv": the paper's plain conv layers).
    encoder: str = "conv"
    conv_lstm: bool = True  # ConvLSTM at the deepest encoder level (paper: on)
    lstm_kernel: int = 3  # px, ConvLSTM gate convolution size
    # The ConvLSTM's scan over the window unrolled into straight-line code (`lax.scan(...,
    # unroll=True)`): the same function and gradients, another program. On XLA:CPU the train and
    # exact meta steps run 1.2-1.9x faster with it, for 1.4x the exact step's temporaries
    # (benchmarks/RESULTS.md, "The ConvLSTM's scan unrolled"): on in the CPU presets (`tiny`,
    # `cpu`, `mini`), off (a while loop) in `paper` until measured on a GPU.
    lstm_unroll: bool = False
    min_depth: float = 0.1  # m, depth = 1 / (disp_min + (disp_max - disp_min) * sigmoid)
    max_depth: float = 100.0  # m
    pose_scale: float = 0.01  # pose head output multiplier (SfMLearner: 0.01)
    norm_eps: float = 1e-5  # epsilon of LayerNorm
    # Rematerialisation (jax.checkpoint, jaxvo/nets/remat.py): "encoders" keeps only each
    # encoder's inputs and outputs for the backward and recomputes the rest (memory against
    # time; the values and gradients are the same). "none" stores every activation.
    remat: str = "none"
    # The networks see the window area-averaged by this factor (height and width must divide
    # by it); their disparities and masks are upsampled back (bilinear), so the warping and the
    # loss run at height x width, as in monodepth2's full-resolution loss: a motion of a fraction
    # of the network's pixel still moves the loss. Not the paper's (paper: 1, the loss at the
    # network's resolution); the run-time cost is the loss at height x width.
    input_downsample: int = 1

    @property
    def network_size(self) -> tuple[int, int]:
        """`(H, W)` the networks run at: `height x width` divided by `input_downsample`."""
        return self.height // self.input_downsample, self.width // self.input_downsample


@dataclasses.dataclass(frozen=True)
class LossConfig:
    """Self-supervised loss weights (section 4.4)."""

    alpha_s: float = 0.85  # SSIM vs L1 mix (paper: 0.85)
    ssim_window: int = 5  # px, SSIM filter size (paper: 5x5)
    lambda_a: float = 1.0  # appearance loss weight (paper: 1)
    lambda_r: float = 0.5  # edge-aware depth smoothness weight (paper: 0.5)
    lambda_m: float = 0.01  # mask regulariser weight (paper: 0.01)
    use_mask: bool = True  # MaskNet on/off
    # Channels of |I_hat - I|_1: "sum" is the paper's L1 norm (section 4.4), "mean" SfMLearner's code.
    l1: str = "sum"
    # Peers' switches for small self-supervised VO (jaxvo/losses/reprojection.py), not the paper's:
    # monodepth2's per-pixel minimum over the reconstructions from both neighbours (needs
    # use_mask=False: it replaces the explainability mask), and its auto-masking of pixels the
    # unwarped neighbour already explains.
    min_reprojection: bool = False
    automask: bool = False
    # Epipolar term (jaxvo/losses/epipolar.py; SfMLearner++, Zhao et al. 2020): weight of the
    # Sampson distance of KLT/RANSAC correspondences under the predicted pose (0: off), and the
    # correspondences per pair (jaxvo/classical/correspondences.py).
    lambda_e: float = 0.0
    epipolar_matches: int = 64
    # SC-SfMLearner's geometry-consistency term (jaxvo/losses/depth_consistency.py; Bian et al.
    # 2019, weight 0.5 there): the normalised difference of each pair's depths through the
    # predicted pose, which ties the translation's scale from pair to pair (0: off).
    lambda_gc: float = 0.0
    # A pose prior per pair, the window's `pose_prior` (B, N - 1, 4, 4) where `prior_known`
    # (B, N - 1) is 1: at run time the refined poses of earlier windows, fed back by
    # `adapt.refine_distill` / `adapt.refine_warp` (not the paper's). `lambda_p` weighs a
    # smooth-L1 pull of the network's pose toward it (jaxvo/losses/pose_prior.py); with
    # `prior_warp` the view synthesis of those pairs warps with the prior (a constant) instead of
    # the network's pose, so that the depth and the mask learn under the refined pose.
    lambda_p: float = 0.0
    prior_warp: bool = False
    # The vehicle's motion model in the view synthesis (not the paper's): every pair warps with
    # the network's pose with its lateral translation (camera x) set to zero, so that the
    # image's sideways motion in a turn can be explained by yaw only (a car does not step
    # sideways; its step bends by half the yaw). The network's lateral output then gets no
    # gradient. At run time `adapt.loss_lateral_zero` sets it per sequence.
    lateral_zero: bool = False
    # The depth's scale held in the view synthesis (not the paper's): each depth map enters the
    # warp as `d g' / g`, g its geometric mean and g' the same held constant (`stop_gradient`),
    # so the loss's gradient cannot move a depth map's overall scale, only its shape, and the
    # translation must match the depth's scale instead. Monocular view synthesis is blind to a
    # common scale of depth and translation: without it online adaptation lets the depth's scale
    # follow PoseNet's speed prior (when the car slows, the adapted depth grows with the
    # network's too-long step, and a refinement holding that depth keeps the step). At run time
    # `adapt.hold_depth_scale` sets it.
    hold_depth_scale: bool = False
    # A pull of the depth's scale toward a reference (not the paper's): `depth_scale_anchor *
    # mean_(b, n) (mean_(h, w) log d - r)^2` over the window's full-resolution depth maps, r the
    # window's `depth_ref` `(B, N)`: at run time (`adapt.depth_scale_anchor`) the log geometric
    # mean of the pretrained (frozen) network's depth of the same frames. A single image's depth
    # does not see the car's speed, so its scale cannot follow PoseNet's speed prior; unlike
    # `hold_depth_scale`, which only removes the gradient along each map's scale, it also reins
    # in the drift that the updates of the depth's shape carry into later frames. 0: off.
    depth_scale_anchor: float = 0.0


@dataclasses.dataclass(frozen=True)
class MetaConfig:
    """Online meta-learning (Eq. 3) and feature alignment (section 4.3)."""

    inner_lr: float = 1e-4  # alpha of the inner step theta - alpha * grad (paper: 1e-4)
    first_order: bool = False  # stop the gradient through the inner gradient (first-order MAML)
    feature_align: bool = True  # align LayerNorm statistics over time (paper: on)
    beta: float = 0.5  # F_i = (1 - beta) F_{i-1} + beta F_hat_i during adaptation (paper: 0.5)
    # Unit of Eqs. 6-7: "window" updates F once per iteration i from F_hat_i pooled over D_i's
    # frames (the paper's reading, section 4.3); "frame" blends per frame inside the window.
    align: str = "window"
    # ConvLSTM state: "window" starts every window D_i from zero, in pretraining and at run time
    # ("the length N of convLSTM is the number of frames in D_i", section 4.2); "stream" carries
    # it from window to window (pretraining hands D_i's state to D_{i+1} only).
    lstm_state: str = "window"
    source_momentum: float = 0.99  # EMA momentum when collecting source statistics F_s in training


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Pretraining (section 5.1)."""

    objective: str = "meta"  # "meta" (Eq. 3) or "naive" (the loss alone; the paper's "standard")
    lr: float = 1e-4  # outer learning rate (paper: 1e-4)
    lr_halve_every: int = 5000  # steps between halvings of inner and outer rates (paper: 5000)
    adam_b1: float = 0.9  # (paper: 0.9)
    adam_b2: float = 0.99  # (paper: 0.99)
    weight_decay: float = 4e-4  # (paper: 4e-4)
    # "coupled": PyTorch Adam's weight_decay, L2 added to the gradient before the moments (the
    # paper's); "decoupled": AdamW, decay applied to the weights after Adam, scaled by the rate.
    weight_decay_mode: str = "coupled"
    batch_size: int = 4  # windows per step (paper: 4)
    steps: int = 20000  # (paper: 20,000)
    # Frames between D_i and D_{i+1}; 0 means N - 1: consecutive windows share one frame and no
    # pair, so every pair is used once ("disjoint"); 1 is a sliding window (overlap N - 1).
    stride: int = 0
    checkpoint_every: int = 1000  # steps
    seed: int = 0
    # Warm start: a model file (`.npz`) or run directory whose parameters and source statistics
    # `F_s` a fresh run starts from, instead of the seed's initialisation (optimizer moments start
    # at zero). Its networks must have the same parameter shapes; the resolution may differ (the
    # convolutions and the pooled pose head do not depend on it), so a model pretrained at 32x96
    # can be fine-tuned at 64x192. "" is off. A resumed run restores its checkpoint instead.
    init: str = ""
    # Validation on a held-aside synthetic sequence (jaxvo/train/validate.py): every `val_every`
    # steps (0: off), `val_frames` frames of town_sunny sequence `val_seq` (not 00-10).
    val_every: int = 0
    val_seq: str = "11"
    val_frames: int = 120
    # Augmentation of the pretraining windows (jaxvo/data/augment.py; issue 12, not the paper's):
    # photometric jitter strength (monodepth2: 0.2), flip and time-reversal probabilities, and
    # the random scale-crop's largest enlargement minus 1 (SfMLearner: 0.15); the camera effects:
    # white-balance strength, per-frame log-exposure drift and the largest pixel-noise sigma.
    aug_jitter: float = 0.0
    aug_flip: float = 0.0
    aug_reverse: float = 0.0
    aug_crop: float = 0.0
    aug_colour: float = 0.0
    aug_drift: float = 0.0
    aug_noise: float = 0.0


@dataclasses.dataclass(frozen=True)
class AdaptConfig:
    """Online adaptation at run time (batch 1, section 5.1)."""

    online: str = "meta"  # "none" (frozen), "naive" (Eq. 2) or "meta" (Eq. 3)
    # The run-time update of theta: "sgd" is Eq. 2 / Eq. 3's plain step theta - lr * g (the
    # paper's reading); "adam" is Adam at `lr` with the pretraining betas.
    optimizer: str = "sgd"
    lr: float = 1e-4  # step size of the run-time update (paper: 1e-4, equal to alpha)
    weight_decay: float = 0.0  # coupled L2 decay of the run-time update (paper: not stated)
    # Pull of the run-time update toward the pretrained theta_0: adds `anchor (theta - theta_0)`
    # to the gradient (L2-SP, Li et al. 2018), which bounds how far a stream can drift from the
    # pretrained weights. 0 is off (paper: none).
    anchor: float = 0.0
    # Weight of an epipolar term added to the run-time loss only (jaxvo/losses/epipolar.py: the
    # Sampson distance of KLT + RANSAC correspondences under the predicted pose; SfMLearner++,
    # Zhao et al. 2020): online adaptation minimises the pretraining loss plus `lambda_e` times
    # it (with a model pretrained with `loss.lambda_e`, the two weights add). 0 is off (paper).
    lambda_e: float = 0.0
    stride: int = 0  # frames between consecutive windows; 0 means N - 1 (disjoint pairs), 1 sliding
    # The meta rule only: check each step that the inner step generalised, i.e. that
    # L(theta', D_{i+1}) < L(theta, D_{i+1}) (one more forward, at theta on D_{i+1}). "update"
    # skips the outer update where it did not; "pose" also takes that window's poses from the
    # forward at theta. "off" (paper): no check.
    gate: str = "off"
    # Direct photometric refinement of each output pose (jaxvo/geometry/refine.py; not in the
    # paper): Gauss-Newton on the warp's residuals at the loss's resolution, the network's
    # depth held fixed, from the network's pose, coarse to fine over `refine_levels` pyramid
    # levels (0: off, the paper), `refine_iters` iterations per level. The lateral translation
    # stays the network's unless `refine_lateral` (with a monocular depth's errors it trades
    # against yaw). Only the poses written change; the losses and updates do not see it.
    refine_levels: int = 0
    refine_iters: int = 8
    refine_lateral: bool = False
    # The vehicle's motion model (not in the paper): "on" starts the refinement from the
    # network's pose with its lateral translation (camera x) set to zero, and its Gauss-Newton
    # keeps its own lateral parameter there unless `refine_lateral` (what is left sideways is
    # the refined rotation's coupling with the forward step, about 1 % of the step). A camera
    # on a car does not move sideways; in a turn its step bends by half the yaw, a lateral part
    # of about 0.009 of the step per degree. Online adaptation trades yaw for lateral
    # translation (jaxvo/pretrained/README.md), which a refinement that holds the network's
    # lateral translation keeps. A handheld camera (TUM) does move sideways. "kitti": "on" for KITTI-layout sequences (a car's), "off" for TUM
    # sequences, image folders and videos (`jaxvo.meta.online.for_sequence`). "off": the
    # network's lateral translation.
    refine_lateral_zero: str = "off"
    # The same motion model in the adaptation's loss (`loss.lateral_zero` at run time; not in
    # the paper): "on" warps every pair of the online updates with zero lateral translation, so
    # that the updates learn yaw instead of a sideways step; "kitti" resolves as
    # `refine_lateral_zero` does (on TUM sequences, folders and videos to "off" with
    # `loss.lateral_zero` False); "off": the pretraining's `loss.lateral_zero`.
    loss_lateral_zero: str = "off"
    # The vehicle's attitude over the road (not in the paper; jaxvo/poses/ground.py): "on" turns
    # each written pose's up direction a fraction `ground_gain` of the way toward the up that the
    # road plane in that frame's depth gives (a complementary filter: the chain's pitch and roll
    # stop accumulating; yaw and the relative translations are the chain's). Only the poses
    # written change; the losses and updates do not see it. "kitti": "on" for KITTI-layout
    # sequences (a car's camera over a road), "off" for TUM sequences, folders and videos, as
    # `refine_lateral_zero`. "off": the chain as it comes.
    ground_attitude: str = "off"
    ground_gain: float = 0.02
    # The depth's scale held in the adaptation's view synthesis (`loss.hold_depth_scale` at run
    # time; not in the paper): the online updates may change each depth map's shape but not its
    # overall scale, so that the depth's scale does not follow PoseNet's speed prior. False: the
    # pretraining's `loss.hold_depth_scale`.
    hold_depth_scale: bool = False
    # The pull of the adapted depth's scale toward the frozen network's on the same frames
    # (`loss.depth_scale_anchor` at run time; not in the paper): the run also steps the
    # pretrained network with a frozen run's stream state (`jaxvo.meta.online.make_reference_step`),
    # and each window carries the log geometric mean of its depth maps (`depth_ref`). 0: the
    # pretraining's `loss.depth_scale_anchor`.
    depth_scale_anchor: float = 0.0
    # Feedback of the refined poses into the adaptation (needs refine_levels > 0): each pair's
    # refined pose becomes that pair's prior in the later windows that contain it (with stride
    # s, the first N - 1 - s pairs of a window and all of the meta rule's D_i), as
    # `loss.lambda_p += refine_distill` and `loss.prior_warp |= refine_warp` at run time. 0 /
    # False: off, the refinement only changes the poses written. `refine_prior_on` says which
    # windows get the prior: "all" (every later window that contains the pair) or "d_i" (the
    # meta rule's inner window D_i only; the outer D_{i+1} and the naive rule's window learn
    # from the network's own poses).
    refine_distill: float = 0.0
    refine_warp: bool = False
    refine_prior_on: str = "all"
    # The refinement's Jacobian: "analytic" (the derivative by the chain rule in closed form,
    # jaxvo/geometry/refine.py; the refined poses agree with autodiff's to 1e-6) or "autodiff"
    # (`jax.jacfwd` through the warp and the sampler, as until the ninth session).
    refine_jacobian: str = "analytic"
    # Left-right mirroring of what the refinement starts from (not in the paper; monodepth's
    # post-processing): with `refine_depth_flip` the depth it holds fixed is the harmonic mean
    # of the window's depth (the disparities' mean) and that of the window mirrored left-right
    # (`jaxvo.meta.task.mirrored_forward`, at the step's new parameters and stream state,
    # mirrored back), so that a left-right bias of the adapted depth, which the refinement
    # turns into yaw, cancels; with `refine_mirror_pose` as well, its start pose is the mean of
    # the network's and the mirrored window's pose vectors. One more network forward a step;
    # the written depth stays the network's. False: off.
    refine_depth_flip: bool = False
    refine_mirror_pose: bool = False
    # Pixel weights of the refinement's residuals by the depth it holds (not in the paper):
    # `(1 + c) d / (d + c median(d))` with c = `refine_far_weight`, so that the pixels nearer
    # than the image's median depth, whose flow the depth's errors move most, count less; 0: off
    # (every pixel 1).
    refine_far_weight: float = 0.0
    # The depth's tilt estimated with the pose (not in the paper): with `refine_tilt` each
    # level's Gauss-Newton also finds the log-slopes `(cx, cy)` of the target's depth across and
    # down the image, `D exp(cx x + cy y)` (x, y in [-1, 1]), under a Gaussian prior of weight
    # `refine_tilt_prior` per residual (jaxvo/geometry/refine.py `depth_tilt`), so that a
    # left-right tilt of the network's depth is not turned into yaw. False: off (the depth as
    # the network gives it); no effect with refine_levels = 0, as refine_far_weight.
    refine_tilt: bool = False
    refine_tilt_prior: float = 1e-6
    # The tilt's terms: 1, the plane `cx x + cy y`; 2, a quadratic (also x^2, x y, y^2).
    refine_tilt_degree: int = 1


@dataclasses.dataclass(frozen=True)
class DataConfig:
    """The synthetic data of a run when no `--data` is given (jaxvo/data/synth, docs/data.md).

    Pretraining renders `source_seqs` of `source` (cached); the experiments adapt on unseen
    target sequences of `target_frames` frames. Nothing here changes the network or a step.
    """

    source: str = "town_sunny"  # source-domain preset of pretraining
    source_seqs: tuple[str, ...] = ("00", "01", "02", "03", "04", "05", "06", "07", "08")
    source_frames: int = 0  # frames per source sequence; 0: the preset's (500)
    target_frames: int = 1000  # frames per unseen target sequence in experiments/
    seed: int = 0  # render seed


@dataclasses.dataclass(frozen=True)
class Config:
    model: ModelConfig = ModelConfig()
    loss: LossConfig = LossConfig()
    meta: MetaConfig = MetaConfig()
    train: TrainConfig = TrainConfig()
    adapt: AdaptConfig = AdaptConfig()
    data: DataConfig = DataConfig()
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
            raise ValueError(f"--set {item!r}: expected section.field=value, e.g. model.window_len=5")
        sub = getattr(cfg, section, None)
        if not dataclasses.is_dataclass(sub):
            raise ValueError(f"--set {item!r}: no config section {section!r}")
        fields = {f.name: f for f in dataclasses.fields(sub)}
        if field not in fields:
            new = RENAMED_FIELDS.get((section, field))
            hint = f"; it is now {section}.{new}" if new else f" (has: {', '.join(fields)})"
            raise ValueError(f"--set {item!r}: {section} has no field {field!r}{hint}")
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
    if assignments:
        try:
            validate(cfg)
        except ValueError as e:
            raise ValueError(f"--set: {e}") from None
    return cfg


def _parse(raw: str) -> Any:
    if raw.lower() in ("true", "false"):  # shell spelling of the Python literals True / False
        return raw.lower() == "true"
    try:
        return ast.literal_eval(raw)
    except (ValueError, SyntaxError):
        return raw  # bare strings such as objective=naive


def to_dict(cfg: Config) -> dict:
    """Plain nested dict (JSON-serialisable) of a config."""
    return dataclasses.asdict(cfg)


# Fields added after models were saved whose default changed what a model means. A record
# without the field was made under the old behaviour, so it reads back with the old value (a
# new field whose default reproduces the old behaviour needs no entry here).
LEGACY = {
    ("loss", "l1"): "mean",
    ("meta", "align"): "frame",
    ("meta", "lstm_state"): "stream",
    ("adapt", "optimizer"): "adam",
}


# Fields renamed after models were saved: (section, old name) -> new name. Records read back
# with the new name (one word per concept: `window` is a window D_i, `window_len` its N).
RENAMED_FIELDS = {("model", "window"): "window_len"}
# Values renamed likewise: (section, field) -> {old value: new value}.
RENAMED_VALUES = {("train", "objective"): {"standard": "naive"}}


# Sections added after models were saved that do not change what a model means: a record
# without one reads back with its defaults.
OPTIONAL_SECTIONS = ("data",)


def from_dict(d: dict) -> Config:
    """Inverse of `to_dict`; lists become tuples. Fields missing from `d` take their `LEGACY`
    value (the behaviour the record was made with) or else the default."""
    sections = {}
    for f in dataclasses.fields(Config):
        if f.name == "name":
            continue
        cls = type(getattr(Config(), f.name))
        if f.name in OPTIONAL_SECTIONS and f.name not in d:
            sections[f.name] = cls()
            continue
        vals = {k: tuple(v) if isinstance(v, list) else v for k, v in d[f.name].items()}
        for (section, old), new in RENAMED_FIELDS.items():
            if section == f.name and old in vals:
                vals[new] = vals.pop(old)
        for (section, field), value in LEGACY.items():
            if section == f.name and field not in vals:
                vals[field] = value
        for (section, field), renamed in RENAMED_VALUES.items():
            if section == f.name and vals.get(field) in renamed:
                vals[field] = renamed[vals[field]]
        sections[f.name] = cls(**vals)
    return Config(name=d.get("name", "custom"), **sections)


def train_stride(cfg: Config) -> int:
    """Frames between `D_i` and `D_{i+1}` in pretraining (`train.stride`, 0 -> N - 1)."""
    return cfg.train.stride or cfg.model.window_len - 1


def adapt_stride(cfg: Config) -> int:
    """Frames between consecutive run-time windows (`adapt.stride`, 0 -> N - 1)."""
    return cfg.adapt.stride or cfg.model.window_len - 1


_CHOICES = {
    ("model", "remat"): REMAT,
    ("loss", "l1"): ("sum", "mean"),
    ("meta", "align"): ("window", "frame"),
    ("meta", "lstm_state"): ("window", "stream"),
    ("train", "objective"): OBJECTIVES,
    ("train", "weight_decay_mode"): ("coupled", "decoupled"),
    ("adapt", "online"): ONLINE_MODES,
    ("adapt", "optimizer"): OPTIMIZERS,
    ("adapt", "gate"): GATES,
    ("adapt", "refine_prior_on"): ("all", "d_i"),
    ("adapt", "refine_jacobian"): ("autodiff", "analytic"),
    ("adapt", "refine_lateral_zero"): ("off", "on", "kitti"),
    ("adapt", "loss_lateral_zero"): ("off", "on", "kitti"),
    ("adapt", "ground_attitude"): ("off", "on", "kitti"),
}


def validate(cfg: Config) -> Config:
    """Checks every numeric range and choice of `cfg`; returns it unchanged.

    Raises:
        ValueError: one line naming the first field out of range, its value and what is expected.
    """
    m, lo, me, t, a, da = cfg.model, cfg.loss, cfg.meta, cfg.train, cfg.adapt, cfg.data

    def need(ok: bool, field: str, value, expected: str) -> None:
        if not ok:
            raise ValueError(f"{field}={value!r}: expected {expected}")

    for (section, field), choices in _CHOICES.items():
        value = getattr(getattr(cfg, section), field)
        new = RENAMED_VALUES.get((section, field), {}).get(value)
        need(value in choices, f"{section}.{field}", value,
             "one of " + ", ".join(map(repr, choices)) + (f" ({value!r} is now {new!r})" if new else ""))
    from jaxvo.nets.encoders import names as encoders  # JAX-free: lists jaxvo/nets/encoders/

    need(m.encoder in encoders(), "model.encoder", m.encoder, "one of " + ", ".join(map(repr, encoders())))
    need(m.height >= 2, "model.height", m.height, "an integer >= 2")
    need(m.width >= 2, "model.width", m.width, "an integer >= 2")
    f = m.input_downsample
    need(isinstance(f, int) and f >= 1, "model.input_downsample", f, "an integer >= 1")
    need(m.height % f == 0 and m.width % f == 0, "model.input_downsample", f,
         f"a factor of model.height={m.height} and model.width={m.width}")
    need(min(m.network_size) >= 2, "model.input_downsample", f,
         "a factor that leaves the networks at least 2x2 px")
    need(m.window_len >= 2, "model.window_len", m.window_len, "at least 2 frames")
    for name in ("depth", "pose", "mask"):
        ch, ks = getattr(m, f"{name}_channels"), getattr(m, f"{name}_kernels")
        need(len(ch) == len(ks) and len(ch) >= 1, f"model.{name}_kernels", ks,
             f"one kernel size per level of model.{name}_channels={ch}")
        need(all(c >= 1 for c in ch), f"model.{name}_channels", ch, "positive channel counts")
        need(all(k >= 1 for k in ks), f"model.{name}_kernels", ks, "positive kernel sizes")
    need(m.pose_hidden >= 1, "model.pose_hidden", m.pose_hidden, "at least 1 unit")
    need(m.num_scales >= 1, "model.num_scales", m.num_scales, "at least 1")
    need(m.lstm_kernel >= 1, "model.lstm_kernel", m.lstm_kernel, "at least 1")
    need(0 < m.min_depth < m.max_depth, "model.min_depth", (m.min_depth, m.max_depth), "0 < min_depth < max_depth")
    need(m.pose_scale > 0, "model.pose_scale", m.pose_scale, "a positive multiplier")
    need(m.norm_eps > 0, "model.norm_eps", m.norm_eps, "a positive epsilon")
    need(0.0 <= lo.alpha_s <= 1.0, "loss.alpha_s", lo.alpha_s, "a weight in [0, 1]")
    need(lo.ssim_window >= 1 and lo.ssim_window % 2 == 1, "loss.ssim_window", lo.ssim_window, "an odd size >= 1")
    for field in ("lambda_a", "lambda_r", "lambda_m", "lambda_e", "lambda_gc", "lambda_p"):
        need(getattr(lo, field) >= 0, f"loss.{field}", getattr(lo, field), "a weight >= 0")
    need(not (lo.min_reprojection and lo.use_mask), "loss.min_reprojection", lo.min_reprojection,
         "False with loss.use_mask=True (the minimum over both neighbours replaces MaskNet's mask: "
         "set loss.use_mask=False)")
    need(lo.epipolar_matches >= 8, "loss.epipolar_matches", lo.epipolar_matches, "at least 8 correspondences a pair")
    need(me.inner_lr >= 0, "meta.inner_lr", me.inner_lr, "a rate >= 0")
    need(0.0 <= me.beta <= 1.0, "meta.beta", me.beta, "a rate in [0, 1]")
    need(0.0 <= me.source_momentum < 1.0, "meta.source_momentum", me.source_momentum, "a momentum in [0, 1)")
    need(t.lr >= 0, "train.lr", t.lr, "a rate >= 0")
    need(t.lr_halve_every >= 1, "train.lr_halve_every", t.lr_halve_every, "at least 1 step")
    need(0.0 <= t.adam_b1 < 1.0, "train.adam_b1", t.adam_b1, "a momentum in [0, 1)")
    need(0.0 <= t.adam_b2 < 1.0, "train.adam_b2", t.adam_b2, "a momentum in [0, 1)")
    need(t.weight_decay >= 0, "train.weight_decay", t.weight_decay, "a decay >= 0")
    need(t.batch_size >= 1, "train.batch_size", t.batch_size, "at least 1 window")
    need(0.0 <= t.aug_jitter < 1.0, "train.aug_jitter", t.aug_jitter, "a strength in [0, 1)")
    need(0.0 <= t.aug_crop <= 1.0, "train.aug_crop", t.aug_crop, "an enlargement in [0, 1] (0.15: up to 1.15x)")
    need(0.0 <= t.aug_colour < 1.0, "train.aug_colour", t.aug_colour, "a strength in [0, 1)")
    need(0.0 <= t.aug_drift <= 0.5, "train.aug_drift", t.aug_drift, "a per-frame log-exposure std in [0, 0.5]")
    need(0.0 <= t.aug_noise <= 0.5, "train.aug_noise", t.aug_noise, "a pixel-noise sigma in [0, 0.5]")
    for field in ("aug_flip", "aug_reverse"):
        need(0.0 <= getattr(t, field) <= 1.0, f"train.{field}", getattr(t, field), "a probability in [0, 1]")
    need(t.steps >= 0, "train.steps", t.steps, "a step count >= 0")
    need(t.stride >= 0, "train.stride", t.stride, "0 (N - 1, disjoint pairs) or a frame count >= 1")
    need(t.checkpoint_every >= 0, "train.checkpoint_every", t.checkpoint_every, "a step count >= 0")
    need(t.val_every >= 0, "train.val_every", t.val_every, "a step count >= 0 (0: no validation)")
    need(t.val_frames >= m.window_len, "train.val_frames", t.val_frames, f"at least the window of {m.window_len} frames")
    need(len(da.source_seqs) >= 1, "data.source_seqs", da.source_seqs, "at least one sequence id")
    need(da.source_frames == 0 or da.source_frames >= m.window_len + train_stride(cfg), "data.source_frames",
         da.source_frames, f"0 (the preset's) or at least D_i and D_(i+1): {m.window_len + train_stride(cfg)} frames")
    need(da.target_frames >= m.window_len, "data.target_frames", da.target_frames, f"at least the window of {m.window_len} frames")
    need(a.lr >= 0, "adapt.lr", a.lr, "a rate >= 0")
    need(a.weight_decay >= 0, "adapt.weight_decay", a.weight_decay, "a decay >= 0")
    need(a.anchor >= 0, "adapt.anchor", a.anchor, "a strength >= 0")
    need(a.depth_scale_anchor >= 0, "adapt.depth_scale_anchor", a.depth_scale_anchor, "a weight >= 0 (0: off)")
    need(cfg.loss.depth_scale_anchor >= 0, "loss.depth_scale_anchor", cfg.loss.depth_scale_anchor, "a weight >= 0 (0: off)")
    need(a.lambda_e >= 0, "adapt.lambda_e", a.lambda_e, "a weight >= 0")
    need(0 <= a.stride <= m.window_len - 1, "adapt.stride", a.stride,
         f"0 (N - 1, disjoint pairs) or 1..window-1={m.window_len - 1}, so that every pair gets a pose")
    need(isinstance(a.refine_levels, int) and a.refine_levels >= 0, "adapt.refine_levels", a.refine_levels,
         "an integer >= 0 (0: off)")
    need(a.refine_levels == 0 or (m.height % 2 ** (a.refine_levels - 1) == 0 and m.width % 2 ** (a.refine_levels - 1) == 0),
         "adapt.refine_levels", a.refine_levels,
         f"at most as many levels as halve {m.height}x{m.width} exactly (H and W divisible by 2^(levels - 1))")
    need(isinstance(a.refine_iters, int) and a.refine_iters >= 1, "adapt.refine_iters", a.refine_iters, "an integer >= 1")
    need(a.refine_distill >= 0, "adapt.refine_distill", a.refine_distill, "a weight >= 0")
    need(a.refine_levels > 0 or not a.refine_depth_flip, "adapt.refine_depth_flip", a.refine_depth_flip,
         "False with adapt.refine_levels=0: it mirrors the refinement's depth")
    need(a.refine_far_weight >= 0, "adapt.refine_far_weight", a.refine_far_weight, "a weight >= 0 (0: off)")
    need(a.refine_tilt_prior >= 0, "adapt.refine_tilt_prior", a.refine_tilt_prior, "a weight >= 0")
    need(a.refine_levels > 0 or a.refine_lateral_zero == "off", "adapt.refine_lateral_zero", a.refine_lateral_zero,
         "'off' with adapt.refine_levels=0: it sets the refinement's start")
    need(0 < a.ground_gain <= 1, "adapt.ground_gain", a.ground_gain,
         "a fraction in (0, 1] of the attitude error removed a frame (adapt.ground_attitude='off' turns it off)")
    need(a.refine_tilt_degree in (1, 2), "adapt.refine_tilt_degree", a.refine_tilt_degree, "1 (a plane) or 2 (a quadratic)")
    need(a.refine_depth_flip or not a.refine_mirror_pose, "adapt.refine_mirror_pose", a.refine_mirror_pose,
         "False without adapt.refine_depth_flip: the mirrored pose comes from the same forward")
    need(a.refine_levels > 0 or not (a.refine_distill > 0 or a.refine_warp), "adapt.refine_distill / refine_warp",
         (a.refine_distill, a.refine_warp), "off (0 / False) with adapt.refine_levels=0: they feed back refined poses")
    return cfg


def paper() -> Config:
    """The paper's settings (section 5.1): 128x416, N = 9, full-width networks. A GPU job."""
    return Config(name="paper")


def cpu() -> Config:
    """A CPU-sized model: 64x208, N = 3, quarter-width networks, 5 encoder levels."""
    return Config(
        name="cpu",
        model=ModelConfig(
            height=64, width=208, window_len=3,
            depth_channels=(8, 16, 32, 64, 128), depth_kernels=(7, 5, 3, 3, 3),
            pose_channels=(8, 16, 32, 64, 128), pose_kernels=(7, 5, 3, 3, 3), pose_hidden=64,
            mask_channels=(8, 16, 32, 64), mask_kernels=(5, 3, 3, 3), num_scales=4, lstm_unroll=True,
        ),
        train=TrainConfig(batch_size=2, steps=2000, checkpoint_every=200, val_every=500),
        data=DataConfig(source_frames=100, target_frames=240),
    )


def tiny() -> Config:
    """The smallest end-to-end config (32x96, N = 3): smoke tests, seconds per compile."""
    return Config(
        name="tiny",
        model=ModelConfig(
            height=32, width=96, window_len=3,
            depth_channels=(4, 8, 16), depth_kernels=(3, 3, 3),
            pose_channels=(4, 8, 16), pose_kernels=(3, 3, 3), pose_hidden=16,
            mask_channels=(4, 8), mask_kernels=(3, 3), num_scales=2, lstm_unroll=True,
        ),
        train=TrainConfig(batch_size=2, steps=40, checkpoint_every=20),
        data=DataConfig(source_seqs=("00", "01"), source_frames=40, target_frames=100),
    )


def micro() -> Config:
    """The `tiny` config with the smallest network that still has every part (ConvLSTM, aligned
    LayerNorm, MaskNet) at 16x32 and one loss scale: the tests' network, compiled in seconds.
    Not a preset of `--config`: nothing is trained with it."""
    t = tiny()
    return dataclasses.replace(
        t, name="micro",
        model=dataclasses.replace(
            t.model, height=16, width=32, window_len=3, depth_channels=(2, 4), depth_kernels=(3, 3),
            pose_channels=(2, 4), pose_kernels=(3, 3), pose_hidden=4, mask_channels=(2, 4), mask_kernels=(3, 3),
            num_scales=1),
    )


def mini() -> Config:
    """The miniature experiments' config (`jaxvo demo`, `experiments/`): the `tiny` network with
    a short CPU schedule: 2,000 steps at lr 1e-3 halved every 1,000, first-order meta-gradient.
    The inner rate alpha, the outer rate and the run-time step are equal, as in the paper (all
    1e-4 there). The smoothness weight is monodepth2's 1e-3, not the paper's 0.5: on
    mean-normalised disparity 0.5 flattens the depth to a constant (docs/fidelity.md)."""
    t = tiny()
    return dataclasses.replace(
        t, name="mini",
        loss=dataclasses.replace(t.loss, lambda_r=1e-3),
        meta=dataclasses.replace(t.meta, first_order=True, inner_lr=1e-3),
        train=dataclasses.replace(t.train, steps=2000, lr=1e-3, lr_halve_every=1000, checkpoint_every=500,
                                  val_every=500),
        adapt=dataclasses.replace(t.adapt, lr=1e-3),
        # 9 x 200 source frames; 240-frame targets (24 s at 10 Hz, ~190 m) in experiments/.
        data=DataConfig(source_frames=200, target_frames=240),
    )


PRESETS = {"paper": paper, "cpu": cpu, "tiny": tiny, "mini": mini}


def variant(base, name: str, assignments: list[str]) -> Config:
    """A config file's config as another one plus `--set` assignments: `base` a preset name or a
    config file's path (`Path(__file__).with_name("mini_batch8.py")` names its neighbour), renamed."""
    return dataclasses.replace(override(load_config(str(base)), assignments), name=name)


def load_config(spec: str) -> Config:
    """A config by preset name (`paper`, `cpu`, `tiny`) or from a `configs/NAME.py` file.

    A file must define `get_config() -> Config`.
    """
    import importlib.util
    import os

    if spec in PRESETS:
        return validate(PRESETS[spec]())
    if not os.path.isfile(spec):
        raise ValueError(f"--config {spec!r}: not a preset ({', '.join(PRESETS)}) and no such file")
    module_spec = importlib.util.spec_from_file_location("_jaxvo_config", spec)
    module = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(module)
    if not hasattr(module, "get_config"):
        raise ValueError(f"{spec}: a config file must define get_config() -> jaxvo.config.Config")
    try:
        cfg = module.get_config()
    except ValueError as e:  # a variant's bad assignment
        raise ValueError(f"{spec}: {e}") from None
    if not isinstance(cfg, Config):
        raise ValueError(f"{spec}: get_config() returned {type(cfg).__name__}, expected jaxvo.config.Config")
    try:
        return validate(cfg)
    except ValueError as e:
        raise ValueError(f"{spec}: {e}") from None
