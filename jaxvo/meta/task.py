"""`L(theta, D_i)`: the self-supervised loss of one window, composed from network and geometry.

For a window of N frames the network predicts depth of every frame and `T_prev_cur` of every
consecutive pair; each pair `(t - 1, t)` reconstructs `I_t` from `I_{t-1}` (Eq. 1) at every
scale, MaskNet weighs the residual, and the losses of section 4.4 are averaged.

With `meta.lstm_state == "window"` (the paper's reading) the ConvLSTM starts every window
from a zero state and the state passes through unchanged, so training and run time see the
same N-frame histories; with `"stream"` the carry flows from window to window.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from jaxvo.config import Config, LossConfig, ModelConfig
from jaxvo.geometry import inverse, inverse_warp, pose_vec_to_matrix, scale_intrinsics
from jaxvo.losses import ScaleTerms, self_supervised_loss
from jaxvo.losses.depth_consistency import depth_consistency_loss
from jaxvo.losses.epipolar import epipolar_loss
from jaxvo.losses.pose_prior import pose_prior_loss
from jaxvo.nets import model


@dataclasses.dataclass(frozen=True)
class Task:
    """What `L(theta, D)` needs besides theta, the state and the window: bound once, static.

    Frozen and hashable, so it is a static argument of `jit` and of the custom VJP of the exact
    meta-gradient. It holds only the settings the loss reads (so runs that differ in anything
    else, rates or schedules, bind equal tasks); `Task.bind` takes them from a full config.
    Pretraining binds `beta = 1` (plain LayerNorm on the source domain); online adaptation binds
    `meta.beta` and `carry_index = stride - 1`.

    Attributes:
        graphdef: network structure (from `model.init`).
        model: the network's config (window length and image size of the windows it takes).
        loss: the loss weights and switches (section 4.4).
        beta: feature-alignment rate (1.0 = plain LayerNorm).
        carry_index: frame after which the stream state is handed to the next window.
        align: `meta.align`, the unit of Eqs. 6-7 (`"window"` or `"frame"`).
        lstm_state: `meta.lstm_state` (`"window"`: zero ConvLSTM state per window; `"stream"`).
    """

    graphdef: Any
    model: ModelConfig
    loss: LossConfig
    beta: float
    carry_index: int
    align: str = "window"
    lstm_state: str = "window"

    @classmethod
    def bind(cls, graphdef, cfg: Config, *, beta: float, carry_index: int) -> Task:
        """The task of `cfg`'s model, loss and `meta.align` / `meta.lstm_state` readings."""
        return cls(graphdef, cfg.model, cfg.loss, beta, carry_index, cfg.meta.align, cfg.meta.lstm_state)


class StreamState(NamedTuple):
    """What a stream carries from window to window: feature statistics and ConvLSTM state."""

    stats: dict
    carry: dict


def initial_state(source_stats: dict, cfg: Config, batch: int) -> StreamState:
    """Stream state at its start: `F_0 = F_s` (Eq. 5) and a zero ConvLSTM state."""
    from jaxvo.nets.statistics import stream_stats

    return StreamState(stream_stats(source_stats, batch), model.init_carry(cfg.model, batch))


def _pairs(x: jax.Array) -> jax.Array:
    """`(B, N - 1, ...)` -> `(B (N - 1), ...)`."""
    return x.reshape((-1,) + x.shape[2:])


def network_forward(params: Any, state: StreamState, images: jax.Array, task: Task) -> tuple[dict, StreamState]:
    """DepthNet and PoseNet on a window `images` `(B, N, H, W, 3)`: `(out, state after it)`.

    `out` as `model.apply` gives it (`depth` and `disp` per scale, `pose` `(B, N - 1, 6)`,
    `observed` statistics); the state's statistics are updated by these networks' layers (the
    MaskNet's, which `task_loss` runs after the warp, are not), and its ConvLSTM carry is the
    stream's unchanged with `lstm_state == "window"` (each window starts from zero).
    """
    per_window = task.lstm_state == "window"
    carry_in = jax.tree.map(jnp.zeros_like, state.carry) if per_window else state.carry
    out, stats, carry = model.apply(task.graphdef, params, state.stats, images, carry_in,
                                    beta=task.beta, carry_index=task.carry_index, align=task.align,
                                    downsample=task.model.input_downsample)
    return out, StreamState(stats, state.carry if per_window else carry)


def task_loss(params: Any, state: StreamState, window: dict, task: Task) -> tuple[jax.Array, dict]:
    """The loss `L(theta, D)` of one window, with the stream state threaded through.

    Args:
        params: network parameters theta.
        state: stream state before the window.
        window: `images` `(B, N, H, W, 3)` in [0, 1] and `K` `(B, 3, 3)` at that resolution;
            with `loss.lambda_e > 0` also `matches` `(B, N - 1, M, 4)` and `match_weight`
            `(B, N - 1, M)` of every pair (jaxvo/classical/correspondences.py); with
            `loss.lambda_p > 0` or `loss.prior_warp` also `pose_prior` `(B, N - 1, 4, 4)` and
            `prior_known` `(B, N - 1)` (online adaptation's refined poses of earlier windows);
            with `loss.depth_scale_anchor > 0` also `depth_ref` `(B, N)`, the log geometric
            mean of a reference depth of each frame (online adaptation's frozen network).
        task: the network and static settings (`Task`).

    Returns:
        `(loss, aux)`; aux holds `state` (the new StreamState), `pose` `(B, N - 1, 6)`,
        `depth` `(B, N, H, W, 1)` at full resolution, `observed` statistics and loss `terms`.
    """
    graphdef, beta, carry_index = task.graphdef, task.beta, task.carry_index
    images, K = window["images"], window["K"]
    b, n, h, w, _ = images.shape
    out, (stats, carry) = network_forward(params, state, images, task)
    T_net = _pairs(pose_vec_to_matrix(out["pose"]))  # T_{t-1 <- t}, (B (N-1), 4, 4)
    prior = task.loss.lambda_p > 0 or task.loss.prior_warp
    if prior and "pose_prior" not in window:
        raise ValueError("loss.lambda_p > 0 or loss.prior_warp needs the window's 'pose_prior' and 'prior_known' "
                         "(online adaptation's adapt.refine_distill / adapt.refine_warp provide them)")
    if task.loss.depth_scale_anchor > 0 and "depth_ref" not in window:
        raise ValueError("loss.depth_scale_anchor > 0 needs the window's 'depth_ref' (B, N) "
                         "(online adaptation's adapt.depth_scale_anchor provides it)")
    T_src_tgt = T_net  # the pose of the view synthesis
    if task.loss.lateral_zero:  # the vehicle's motion model: no sideways step
        T_src_tgt = T_src_tgt.at[:, 0, 3].set(0.0)
    if task.loss.prior_warp:  # the known pairs warp with their prior, a constant
        known = _pairs(window["prior_known"])[:, None, None] > 0
        T_src_tgt = jnp.where(known, jax.lax.stop_gradient(_pairs(window["pose_prior"])), T_src_tgt)

    depths = [_held_scale(d) for d in out["depth"]] if task.loss.hold_depth_scale else out["depth"]
    pyramid, warped_full = [], None
    for s, depth in enumerate(depths):
        hs, ws = depth.shape[2:4]
        img = images if s == 0 else jax.image.resize(images, (b, n, hs, ws, 3), "linear")
        Ks = jnp.repeat(scale_intrinsics(K, ws / w, hs / h), n - 1, axis=0)
        warped, valid = inverse_warp(_pairs(img[:, :-1]), _pairs(depth[:, 1:]), T_src_tgt, Ks)
        pyramid.append((img, warped, valid, Ks))
        if s == 0:
            warped_full = warped

    masks = [None] * len(pyramid)
    observed = dict(out["observed"])
    if task.loss.use_mask:
        target = _pairs(images[:, 1:])
        # No stop_gradient on the mask's input: the loss stays one differentiable function of
        # theta, so its gradient (and the exact meta-gradient) is the true one.
        inputs = jnp.concatenate([target, warped_full, jnp.abs(warped_full - target)], -1)
        mask_out, stats = model.apply_mask(graphdef, params, stats, inputs.reshape(b, n - 1, h, w, 9),
                                           beta=beta, carry_index=carry_index, align=task.align,
                                           downsample=task.model.input_downsample)
        masks = [_pairs(m) for m in mask_out["mask"]]
        observed.update(mask_out["observed"])

    if task.loss.min_reprojection:
        scales = [_both_neighbours(img, warped, valid, depth, disp, T_src_tgt, Ks)
                  for (img, warped, valid, Ks), depth, disp in zip(pyramid, depths, out["disp"])]
    else:
        scales = [
            ScaleTerms(_pairs(img[:, 1:]), warped, valid, mask, _pairs(disp[:, 1:]), source=_pairs(img[:, :-1]))
            for (img, warped, valid, _), mask, disp in zip(pyramid, masks, out["disp"])
        ]
    loss, terms = self_supervised_loss(scales, task.loss)
    if task.loss.lambda_e > 0:
        if "matches" not in window:
            raise ValueError("loss.lambda_e > 0 needs the window's 'matches' and 'match_weight' "
                             "(jaxvo.classical.correspondences.with_matches)")
        epi = epipolar_loss(T_net, _pairs(window["matches"]), _pairs(window["match_weight"]),
                            pyramid[0][3])  # the full-resolution intrinsics of every pair
        loss = loss + task.loss.lambda_e * epi
        terms = {**terms, "epipolar": epi}
    if task.loss.lambda_gc > 0:  # every scale's depths of each pair, through its predicted pose
        gc = jnp.mean(jnp.stack([
            depth_consistency_loss(_pairs(depth[:, 1:]), _pairs(depth[:, :-1]), T_src_tgt, Ks)
            for (_, _, _, Ks), depth in zip(pyramid, depths)]))
        loss = loss + task.loss.lambda_gc * gc
        terms = {**terms, "depth_consistency": gc}
    if task.loss.lambda_p > 0:
        pp = pose_prior_loss(_pairs(out["pose"]), _pairs(window["pose_prior"]), _pairs(window["prior_known"]))
        loss = loss + task.loss.lambda_p * pp
        terms = {**terms, "pose_prior": pp}
    if task.loss.depth_scale_anchor > 0:
        sa = depth_scale_pull(out["depth"][0], window["depth_ref"])
        loss = loss + task.loss.depth_scale_anchor * sa
        terms = {**terms, "depth_scale_anchor": sa}
    aux = {"state": StreamState(stats, carry), "pose": out["pose"], "depth": out["depth"][0],
           "observed": observed, "terms": terms}
    return loss, aux


def _held_scale(depth: jax.Array) -> jax.Array:
    """`depth` `(B, N, H, W, 1)` with the gradient along each map's overall scale removed:
    `d g' / g`, g the map's geometric mean and g' the same under `stop_gradient` (`loss.hold_depth_scale`)."""
    g = jnp.exp(log_scale(depth))[:, :, None, None, None]
    return depth * jax.lax.stop_gradient(g) / g


def log_scale(depth: jax.Array) -> jax.Array:
    """`(B, N)`: the log geometric mean of each depth map of `depth` `(B, N, H, W, 1)`."""
    return jnp.mean(jnp.log(depth), axis=(2, 3, 4))


def depth_scale_pull(depth: jax.Array, ref: jax.Array) -> jax.Array:
    """`mean_(b, n) (log_scale(depth) - ref)^2`: how far each map's scale is from its reference
    `ref` `(B, N)` (a log geometric mean; `loss.depth_scale_anchor`)."""
    return jnp.mean(jnp.square(log_scale(depth) - jax.lax.stop_gradient(ref)))


# A pose vector under x -> -x: M T M, M = diag(-1, 1, 1). A tuple, so that importing this module
# does not start a JAX backend.
MIRROR = (1.0, -1.0, -1.0, -1.0, 1.0, 1.0)


def mirrored_forward(params: Any, state: StreamState, window: dict, task: Task) -> tuple[jax.Array, jax.Array]:
    """The network's depth and poses of the window mirrored left-right, mirrored back.

    The forward runs on the window with its image columns reversed (the stream state's spatial
    ConvLSTM carry reversed with them; the statistics are per layer and do not change), and its
    outputs are mirrored back: what the network says of this window with the left-right roles
    of the image swapped. A pose under the mirror `x -> -x` is `M T M` with `M = diag(-1, 1, 1)`:
    for `(rx, ry, rz, tx, ty, tz)` vectors, the y and z rotations and the x translation change
    sign (`MIRROR`), whatever the order of the Euler factors.

    Returns:
        depth `(B, N, H, W, 1)` at full resolution and pose vectors `(B, N - 1, 6)` of `T_prev_cur`.
    """
    flip = lambda x: x[:, :, ::-1]  # noqa: E731  (a carry leaf, (B, h, w, C))
    carry = jax.tree.map(jnp.zeros_like if task.lstm_state == "window" else flip, state.carry)
    out, _, _ = model.apply(task.graphdef, params, state.stats, window["images"][:, :, :, ::-1], carry,
                            beta=task.beta, carry_index=task.carry_index, align=task.align,
                            downsample=task.model.input_downsample)
    return out["depth"][0][:, :, :, ::-1], out["pose"] * jnp.asarray(MIRROR, out["pose"].dtype)


def _both_neighbours(img, warped_prev, valid_prev, depth, disp, T_src_tgt, Ks) -> ScaleTerms:
    """`loss.min_reprojection`'s terms of one scale: every frame `t` of the window rebuilt from
    `t - 1` (the pair's forward warp, given) and from `t + 1` (warped with `T_{t+1 <- t}`, the
    inverse of the next pair's pose); a frame without that neighbour gets `valid = 0` there.

    Args:
        img: `(B, N, h, w, 3)` the window at this scale; depth, disp `(B, N, h, w, 1)`.
        warped_prev, valid_prev: `(B (N - 1), h, w, C)` frames 1..N-1 rebuilt from their previous.
        T_src_tgt: `(B (N - 1), 4, 4)` `T_{t-1 <- t}`; Ks `(B (N - 1), 3, 3)` at this scale.
    """
    b, n = img.shape[:2]
    warped_next, valid_next = inverse_warp(_pairs(img[:, 1:]), _pairs(depth[:, :-1]), inverse(T_src_tgt), Ks)

    def per_frame(prev, nxt, like):  # (B (N-1), ...) each -> (B N, 2, ...)
        pad = jnp.zeros((b, 1) + like.shape[2:], like.dtype)
        prev = jnp.concatenate([pad, prev.reshape((b, n - 1) + prev.shape[1:])], axis=1)
        nxt = jnp.concatenate([nxt.reshape((b, n - 1) + nxt.shape[1:]), pad], axis=1)
        return jnp.stack([prev, nxt], axis=2).reshape((b * n, 2) + like.shape[2:])

    return ScaleTerms(
        target=img.reshape((b * n,) + img.shape[2:]),
        warped=per_frame(warped_prev, warped_next, img),
        valid=per_frame(valid_prev, valid_next, disp),
        mask=None,
        disp=disp.reshape((b * n,) + disp.shape[2:]),
        source=per_frame(_pairs(img[:, :-1]), _pairs(img[:, 1:]), img),
    )
