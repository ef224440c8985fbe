"""Online adaptation (section 4, Eq. 2 / Eq. 3): a pretrained model runs over a stream and adapts.

Batch 1. Windows `W_k` of `N = cfg.model.window_len` frames start `s = adapt_stride(cfg)` frames
apart (`1 <= s <= N - 1`; the default `adapt.stride = 0` is `s = N - 1`, so consecutive windows
share one frame and every pair is estimated and learnt from once); the newest frame of `W_k` is `t = k s + N - 1`. Feature alignment
uses `beta = cfg.meta.beta` (paper: 0.5) when `cfg.meta.feature_align`, else 1.0 (plain LN);
the stream state starts at `initial_state(F_s)` (`F_0 = F_s`, zero ConvLSTM) and is handed
from window to window after frame `carry_index = s - 1`, i.e. it is the state *before* the
next window's first frame.

Order of events per step (causal: a frame's pose is predicted by parameters that have seen
only earlier frames, and only then may an update use it):

- `none`:  pose of `W_t`'s newest pairs from a forward at the frozen theta.
- `naive` (Eq. 2): `(L, g) = value_and_grad L(theta_t, W_t)`; the poses come from that same
  forward at theta_t (which has seen frames < t only); then `theta_{t+1} = Adam(theta_t, g)`.
- `meta` (Eq. 3): with `D_i = W_{t-s}` (previous window) and `D_{i+1} = W_t`,
  `meta_value_and_grad(theta_t, S_i, D_i, D_{i+1})`; the poses of `W_t`'s newest pairs are read
  from the outer forward at `theta' = theta_t - alpha grad L(theta_t, D_i)` (seen: frames < t);
  then theta is updated with the meta-gradient. The state carried to the next step is the inner
  forward's state, the state before `D_{i+1}` (i.e. `S_{i+1}`), so the next step's inner loss on
  `D_{i+1}` starts where this one's outer loss did.

The first window gives all its `N - 1` pairs. In `none`/`naive` it is an ordinary step; in
`meta` it has no previous window, so the same jitted step runs with `D_i = D_{i+1} = W_0`,
reads the poses from the inner forward at theta_0 (a plain forward) and applies no update.
After the first window each step emits its newest `s` pairs. With `s > 1`, frames after the
last complete window get their poses from one frozen forward on the window ending at the last
frame (current theta, carried state; no update).

Updates (`cfg.adapt.optimizer`): `sgd`, the plain step `theta - lr g` of Eq. 2 and of Eq. 3's
outer update (the paper's reading, lr = alpha = 1e-4), or `adam` at `lr` with the pretraining
betas (0.9, 0.99); either with an optional coupled L2 decay `adapt.weight_decay` and an
optional pull toward the pretrained theta_0, `adapt.anchor` (L2-SP; theta_0 is kept in the
optimizer state). The optimizer state lives in `OnlineState`. `meta` may check each step that
its inner step generalised (`adapt.gate`: one more forward at theta on D_{i+1}; the update, and
with "pose" the poses, are taken only where `L(theta', D_{i+1}) < L(theta, D_{i+1})`). Each step also reports the size of its update `|theta_{t+1} -
theta_t|` and, for `meta`, of the inner step `|theta' - theta_t|`, so a run shows whether the
inner step of Eq. 3 does anything; and (`meta.align=window`) how far the aligned statistics drift
from plain LayerNorm's along the sequence (`alignment_drift`, `align_drift` in the metrics). A non-finite loss or gradient keeps
the previous parameters and optimizer state (`jnp.where` inside the step) and is counted in
`OnlineState.skips`; a non-finite stream state keeps the previous one. On the host a non-finite
relative pose is replaced by the last finite one and counted.

With `adapt.refine_levels > 0` each written pose is refined by direct alignment after the step
(`refine_outputs`). With `adapt.refine_warp` / `adapt.refine_distill` the refined poses are fed
back: the state keeps the latest window's (`prev['pose_prior']`), and a later window that
contains a refined pair learns with it as that pair's prior (`loss.prior_warp`: the warp's pose;
`loss.lambda_p`: a pull of PoseNet toward it), in every such window or, with
`adapt.refine_prior_on = "d_i"`, only in the meta rule's inner window D_i.

One jit site per mode (`make_step`), traced once (`chex.assert_max_traces`); the online state
is donated, so memory stays flat. This module holds the pure steps only; the host loop over a
sequence (prefetch, pose files, checkpoints, metrics) is `jaxvo.run.adapt.adapt_sequence`.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from typing import Any, Callable, NamedTuple

import chex
import jax
import jax.flatten_util
import jax.numpy as jnp
import optax

from jaxvo import aot
from jaxvo.config import AdaptConfig, Config, ModelConfig, adapt_stride, to_dict
from jaxvo.geometry import matrix_to_pose_vec, pose_vec_to_matrix
from jaxvo.geometry.refine import refine_pose
from jaxvo.meta.objective import meta_value_and_grad, naive_value_and_grad
from jaxvo.meta.task import StreamState, Task, initial_state, log_scale, mirrored_forward, network_forward, task_loss
from jaxvo.modes import ONLINE_MODES as MODES, OPTIMIZERS
from jaxvo.runtime import step_compiler_options

_STEP_IDS = itertools.count()  # numbers the steps `make_step` builds in this process


class OnlineState(NamedTuple):
    """Everything the online step carries from window to window (donated to the step)."""

    params: Any  # theta_t
    opt_state: Any  # Adam state (`()` for `none`)
    stream: StreamState  # feature statistics and ConvLSTM state before the next window (meta: before D_i)
    prev: dict  # meta: the previous window D_i (`images` (1, N, H, W, 3), `K` (1, 3, 3)); {} otherwise
    step: jax.Array  # int32, windows processed
    skips: jax.Array  # int32, updates skipped for a non-finite loss or gradient


def run_time_config(cfg: Config) -> Config:
    """The config online adaptation runs: the pretraining loss plus the run-time terms.

    `loss.lambda_e` becomes `loss.lambda_e + adapt.lambda_e`; where the refined poses are fed
    back (`feeds_back`), `loss.lambda_p` gains `adapt.refine_distill` and `loss.prior_warp`
    `adapt.refine_warp`; `adapt.loss_lateral_zero = "on"` sets `loss.lateral_zero`,
    `adapt.hold_depth_scale` `loss.hold_depth_scale` and a positive `adapt.depth_scale_anchor`
    `loss.depth_scale_anchor`; everything else is `cfg`. The
    online state, the step and the host's matcher (`jaxvo.run.adapt`) all read this one.
    """
    a, lo = cfg.adapt, cfg.loss
    if (a.lambda_e <= 0 and not feeds_back(cfg) and a.loss_lateral_zero != "on" and not a.hold_depth_scale
            and a.depth_scale_anchor <= 0):
        return cfg
    return dataclasses.replace(cfg, loss=dataclasses.replace(
        lo, lambda_e=lo.lambda_e + a.lambda_e, lambda_p=lo.lambda_p + a.refine_distill,
        prior_warp=lo.prior_warp or bool(a.refine_warp), lateral_zero=lo.lateral_zero or a.loss_lateral_zero == "on",
        hold_depth_scale=lo.hold_depth_scale or bool(a.hold_depth_scale),
        depth_scale_anchor=a.depth_scale_anchor if a.depth_scale_anchor > 0 else lo.depth_scale_anchor))


def feeds_back(cfg: Config) -> bool:
    """Whether the refined poses are fed back into the adaptation (`adapt.refine_distill` /
    `adapt.refine_warp`, with `adapt.refine_levels > 0`): then every rule's state keeps the
    refined poses of the latest window (`OnlineState.prev['pose_prior']`)."""
    a = cfg.adapt
    return a.refine_levels > 0 and (a.refine_distill > 0 or bool(a.refine_warp))


def feature_beta(cfg: Config) -> float:
    """Feature-alignment rate at run time: `cfg.meta.beta` (paper: 0.5), or 1.0 without alignment."""
    return cfg.meta.beta if cfg.meta.feature_align else 1.0


class AnchorState(NamedTuple):
    """The pretrained parameters theta_0 that `anchored` pulls toward."""

    anchor: Any


def anchored(strength: float) -> optax.GradientTransformation:
    """Adds `strength (theta - theta_0)` to the gradient, theta_0 being the parameters at `init`.

    The gradient of `strength / 2 |theta - theta_0|^2` (L2-SP, Li et al. 2018): where
    `add_decayed_weights` pulls toward zero, this pulls toward the pretrained weights, so that a
    long stream's updates cannot drift arbitrarily far from them.
    """

    def init(params):
        return AnchorState(jax.tree.map(jnp.asarray, params))

    def update(updates, state, params=None):
        if params is None:
            raise ValueError("anchored: the update needs the parameters")
        return jax.tree.map(lambda g, p, p0: g + strength * (p - p0), updates, params, state.anchor), state

    return optax.GradientTransformation(init, update)


def online_optimizer(cfg: Config) -> optax.GradientTransformation:
    """The run-time update: `sgd` (Eq. 2 / Eq. 3, `theta - lr g`) or `adam` at `cfg.adapt.lr`.

    `adam` uses the pretraining betas (paper: 0.9, 0.99). A positive `adapt.weight_decay` adds
    coupled L2 decay (to the gradient, before the optimizer), as PyTorch's `weight_decay`; a
    positive `adapt.anchor` adds the pull `anchor (theta - theta_0)` toward the pretrained
    weights (`anchored`), also before the optimizer.
    """
    a = cfg.adapt
    if a.optimizer not in OPTIMIZERS:
        raise ValueError(f"adapt.optimizer={a.optimizer!r}: expected one of {', '.join(OPTIMIZERS)}")
    if a.optimizer == "sgd":
        rule = optax.sgd(a.lr)
    else:
        rule = optax.adam(a.lr, b1=cfg.train.adam_b1, b2=cfg.train.adam_b2)
    before = []  # terms added to the gradient before the rule
    if a.weight_decay > 0:
        before.append(optax.add_decayed_weights(a.weight_decay))
    if a.anchor > 0:
        before.append(anchored(a.anchor))
    return optax.chain(*before, rule) if before else rule


def check_mode(cfg: Config, online: str) -> None:
    """Validates the mode and the stride against the window length."""
    if online not in MODES:
        raise ValueError(f"online mode {online!r}: expected one of {', '.join(MODES)}")
    n, s = cfg.model.window_len, adapt_stride(cfg)
    if not 1 <= s <= n - 1:
        raise ValueError(f"adapt.stride={s}: must be between 1 and window-1={n - 1} so that every pair gets a pose")


def init_online_state(params, source_stats: dict, cfg: Config, *, online: str) -> OnlineState:
    """The online state at the start of a stream: a copy of theta, fresh Adam, `F_0 = F_s`.

    Args:
        params: pretrained theta (copied: the step donates its state).
        source_stats: `F_s`, `{name: FeatureStats(mean (), var ())}`.
        cfg: configuration.
        online: 'none', 'naive' or 'meta'.

    Returns:
        the OnlineState.
    """
    check_mode(cfg, online)
    cfg = run_time_config(cfg)
    rule = RULES[online]
    opt_state = online_optimizer(cfg).init(_flat(params)) if rule.learns else ()
    m = cfg.model
    prev = {}
    if rule.two_windows:
        prev = {"images": jnp.zeros((1, m.window_len, m.height, m.width, 3), jnp.float32),
                "K": jnp.zeros((1, 3, 3), jnp.float32)}
        if cfg.loss.lambda_e > 0:
            prev["matches"] = jnp.zeros((1, m.window_len - 1, cfg.loss.epipolar_matches, 4), jnp.float32)
            prev["match_weight"] = jnp.zeros((1, m.window_len - 1, cfg.loss.epipolar_matches), jnp.float32)
        if cfg.loss.depth_scale_anchor > 0:
            prev["depth_ref"] = jnp.zeros((1, m.window_len), jnp.float32)
    if feeds_back(cfg):  # the refined poses of the latest window's pairs (none known yet)
        p = m.window_len - 1
        prev["pose_prior"] = jnp.broadcast_to(jnp.eye(4, dtype=jnp.float32), (1, p, 4, 4))
        prev["prior_known"] = jnp.zeros((1, p), jnp.float32)
    state = OnlineState(params, opt_state, initial_state(source_stats, cfg, 1), prev,
                        jnp.zeros((), jnp.int32), jnp.zeros((), jnp.int32))
    return _fresh(state)


def _fresh(tree):
    """`tree` in fresh, distinct buffers: a step donates its state, and neither the caller's
    params nor shared constants (broadcast statistics, zero moments) may be donated or donated twice."""
    return jax.tree.map(lambda x: jnp.array(x, copy=True), tree)


def _flat(tree) -> jax.Array:
    """All leaves of a float32 tree as one vector (`ravel_pytree`'s order)."""
    return jax.flatten_util.ravel_pytree(tree)[0]


def _all_finite(tree) -> jax.Array:
    """True when every leaf of `tree` is finite (one reduction over the raveled leaves)."""
    return jnp.all(jnp.isfinite(_flat(tree))) if jax.tree.leaves(tree) else jnp.bool_(True)


def _select(pred, a, b):
    """`a` where `pred` else `b`, leaf by leaf (a scalar `pred`)."""
    return jax.tree.map(lambda x, y: jnp.where(pred, x, y), a, b)


def _update(opt, state: OnlineState, loss, grads, apply):
    """Update guarded against non-finite loss/gradients -> (params, opt_state, skips, |update|).

    The rule runs on the parameters raveled into one vector (the rules are elementwise, so the
    result is the per-leaf one): one fused update instead of one per leaf, which keeps the
    compiled step small (about a hundred leaves otherwise give several hundred tiny fusions).
    """
    flat, unravel = jax.flatten_util.ravel_pytree(state.params)
    g = _flat(grads)
    updates, opt_state = opt.update(g, state.opt_state, flat)
    finite = jnp.isfinite(loss) & jnp.all(jnp.isfinite(g))
    take = finite & apply
    skips = state.skips + (apply & ~finite).astype(jnp.int32)
    size = jnp.where(take, jnp.linalg.norm(updates), 0.0)
    params = unravel(jnp.where(take, optax.apply_updates(flat, updates), flat))
    return params, _select(take, opt_state, state.opt_state), skips, size


def _distance(a, b) -> jax.Array:
    """`|a - b|` over all leaves of two parameter trees."""
    return jnp.linalg.norm(_flat(a) - _flat(b))


def alignment_drift(aux: dict) -> jax.Array:
    """How far the aligned statistics `F_i` are from plain LayerNorm's `F_hat_i` on the window.

    The mean over normalisation layers of `|mu_i - mu_hat_i| / sigma_hat_i + |log(sigma_i^2 /
    sigma_hat_i^2)|`: 0 when alignment is plain LN (beta = 1); it grows as the carried (source)
    statistics pull the normalisation away from the window's own. Per-window alignment only
    (`meta.align=window`, where both are one value per layer); batch 1.
    """
    terms = []
    for name, hat in aux["observed"].items():
        f = aux["state"].stats[name]
        mean, var = jnp.mean(f.mean), jnp.mean(f.var)
        terms.append(jnp.abs(mean - hat.mean) * jax.lax.rsqrt(hat.var + 1e-12)
                     + jnp.abs(jnp.log((var + 1e-12) / (hat.var + 1e-12))))
    return jnp.mean(jnp.stack(terms)) if terms else jnp.float32(0.0)


def _outputs(pose: jax.Array, loss: jax.Array, aux: dict, update=0.0, inner=0.0, shut=False) -> dict:
    """What leaves the device each step: relative poses `(N - 1, 4, 4)`, the loss, the sizes of
    the update `|theta_{t+1} - theta_t|` and of the inner step `|theta' - theta_t|` (meta), the
    alignment drift of the forward the poses came from, and whether `adapt.gate` shut (meta)."""
    return {"T_prev_cur": pose_vec_to_matrix(pose[0]), "loss": loss, "depth": aux["depth"][0, ..., 0],
            "update_norm": jnp.asarray(update, jnp.float32), "inner_norm": jnp.asarray(inner, jnp.float32),
            "align_drift": alignment_drift(aux), "gate_shut": jnp.asarray(shut, jnp.bool_)}


def _check_window(window: dict, m: ModelConfig) -> None:
    """Asserts a batch-1 window at the model's resolution."""
    chex.assert_shape(window["images"], (1, m.window_len, m.height, m.width, 3))
    chex.assert_shape(window["K"], (1, 3, 3))


def _frozen_step(state: OnlineState, window: dict, *, task: Task, **_) -> tuple[OnlineState, dict]:
    """`none`: a forward at the frozen theta."""
    _check_window(window, task.model)
    loss, aux = task_loss(state.params, state.stream, window, task)
    stream = _select(_all_finite(aux["state"]), aux["state"], state.stream)
    return state._replace(stream=stream, step=state.step + 1), _outputs(aux["pose"], loss, aux)


def _naive_step(state: OnlineState, window: dict, *, task: Task, opt, **_) -> tuple[OnlineState, dict]:
    """`naive` (Eq. 2): loss, gradient and poses from one forward on W_t at theta_t; then Adam."""
    _check_window(window, task.model)
    (loss, aux), grads = naive_value_and_grad(state.params, state.stream, window, task)
    params, opt_state, skips, size = _update(opt, state, loss, grads, jnp.bool_(True))
    stream = _select(_all_finite(aux["state"]), aux["state"], state.stream)
    new = OnlineState(params, opt_state, stream, state.prev, state.step + 1, skips)
    return new, _outputs(aux["pose"], loss, aux, size)


def _meta_step(state: OnlineState, window: dict, *, task: Task, opt, alpha, first_order,
               gate: str = "off") -> tuple[OnlineState, dict]:
    """`meta` (Eq. 3): D_i = previous window, D_{i+1} = W_t; poses from the outer forward at theta'.

    `gate` (`adapt.gate`): "update" applies the update only where the inner step lowered the
    loss of D_{i+1} (`L(theta', D_{i+1}) < L(theta, D_{i+1})`); "pose" also reads that window's
    poses from the forward at theta where it did not.
    """
    _check_window(window, task.model)
    first = state.step == 0
    d_i = _select(first, window, state.prev)
    # scan: the first-order step compiles its loss-and-gradient once (a faster cold start).
    (loss, aux), grads = meta_value_and_grad(state.params, state.stream, d_i, window, task, alpha=alpha,
                                             first_order=first_order, scan=True)
    mid = aux["inner"]["state"]  # S_{i+1}: the state before D_{i+1} = W_t
    # Where the poses come from: the outer forward at theta', except on the first window (the
    # inner forward on W_0 at theta_0, a plain forward) and, with gate "pose", where it shuts.
    at_theta, read, read_loss, shut = first, aux["inner"], aux["inner_loss"], jnp.bool_(False)
    if gate != "off":
        # Did the inner step on D_i generalise to D_{i+1}? The outer loss at theta, same state.
        base_loss, base = task_loss(state.params, mid, window, task)
        shut = ~first & ~(loss < base_loss)
        if gate == "pose":
            at_theta = first | shut
            read = _select(first, aux["inner"], base)
            read_loss = jnp.where(first, aux["inner_loss"], base_loss)
    pose = jnp.where(at_theta, read["pose"], aux["outer"]["pose"])
    drift = jnp.where(at_theta, alignment_drift(read), alignment_drift(aux["outer"]))
    loss = jnp.where(at_theta, read_loss, loss)
    params, opt_state, skips, size = _update(opt, state, loss, grads, ~first & ~shut)
    stream = _select(first | ~_all_finite(mid), state.stream, mid)
    new = OnlineState(params, opt_state, stream, window, state.step + 1, skips)
    inner = jnp.where(first, 0.0, _distance(aux["adapted"], state.params))
    out = _outputs(pose, loss, aux["outer"], size, inner, shut)
    depth = jnp.where(at_theta, read["depth"][0, ..., 0], out["depth"])
    return new, {**out, "align_drift": drift, "depth": depth}


class Rule(NamedTuple):
    """One online-adaptation rule: an entry of `RULES`, the only place a rule is defined.

    Attributes:
        step: the pure step `(state, window, *, task, opt, alpha, first_order) -> (state,
            outputs)` (`outputs` as `make_step` returns; unused keywords go to `**_`).
        learns: it updates theta, so it has an optimiser state and reports update sizes.
        two_windows: it learns from `(D_i, D_{i+1})` = (previous, current window) as Eq. 3: it
            keeps the previous window in `OnlineState.prev`, has an inner step (`meta.inner_lr`,
            exact or first-order), and its first window applies no update.
    """

    step: Callable
    learns: bool
    two_windows: bool


# name -> rule. A new rule is one entry here (its name also goes into the JAX-free
# `jaxvo.modes.ONLINE_MODES` for the CLI) and a test in tests/adapt/ (docs/adapt.md, "A new rule").
RULES: dict[str, Rule] = {
    "none": Rule(_frozen_step, learns=False, two_windows=False),
    "naive": Rule(_naive_step, learns=True, two_windows=False),
    "meta": Rule(_meta_step, learns=True, two_windows=True),
}
assert tuple(RULES) == MODES, "jaxvo.modes.ONLINE_MODES must name the rules of RULES, in order"


def far_weight(depth: jax.Array, c: float) -> jax.Array:
    """`adapt.refine_far_weight`'s pixel weights `(1 + c) d / (d + c median(d))` of depths
    `(..., H, W, 1)`, the median over each image: 1 at the median depth, toward 0 near the
    camera and `1 + c` far from it (c -> 0: all 1; large c: proportional to depth)."""
    median = jnp.median(depth.reshape(*depth.shape[:-3], -1), axis=-1)[..., None, None, None]
    return (1.0 + c) * depth / (depth + c * median)


def refine_outputs(window: dict, out: dict, a: AdaptConfig, *, which: jax.Array | None = None) -> dict:
    """`out` with its relative poses refined by direct photometric alignment (`adapt.refine_*`,
    `jaxvo.geometry.refine`): pair j's target is frame j + 1 with the depth of the forward the
    poses came from, its source frame j, at the window's (the loss's) resolution; with
    `adapt.refine_far_weight` its residuals weighted by `far_weight` of that depth; with
    `adapt.refine_tilt` that depth's tilt estimated with the pose (`refine_pose(depth_tilt=...)`);
    with `adapt.refine_lateral_zero = "on"` from the poses with their lateral translation set to
    zero ("kitti" must have been resolved for the sequence: `for_sequence`).

    `which` `(N - 1,)` bool (traced): the pairs to refine, the others left as they are; the
    pairs then go through one `lax.scan` whose body refines its pair or passes it
    (`lax.cond`), so the refinement is compiled once whichever pairs a window refines (a
    `lax.cond` between two vmapped refinements, one per set of pairs, compiled it twice: about
    10 s more of the shipped model's cold start, benchmarks/RESULTS.md). None: every pair, vmapped.
    """
    images, K = window["images"][0], window["K"][0]
    depth = out["depth"][..., None]
    T = jax.lax.stop_gradient(out["T_prev_cur"])
    _check_resolved(a)
    if a.refine_lateral_zero == "on":  # the vehicle's motion model: no sideways step
        T = T.at[..., 0, 3].set(0.0)
    refine = functools.partial(refine_pose, levels=a.refine_levels, iters=a.refine_iters,
                               translation=(bool(a.refine_lateral), True, True), jacobian=a.refine_jacobian,
                               K=K, **({"depth_tilt": a.refine_tilt_prior, "tilt_degree": a.refine_tilt_degree}
                                        if a.refine_tilt else {}))
    pairs = (images[1:], images[:-1], depth[1:], T)
    if a.refine_far_weight > 0:
        pairs = (*pairs, far_weight(depth[1:], a.refine_far_weight))
        unweighted = refine
        refine = lambda target, source, d, T0, w: unweighted(target, source, d, T0, weight=w)  # noqa: E731
    if which is None:
        return {**out, "T_prev_cur": jax.vmap(refine)(*pairs)}

    def one(_, pair):
        *inputs, on = pair
        return None, jax.lax.cond(on, lambda: refine(*inputs), lambda: inputs[3])

    _, new = jax.lax.scan(one, None, (*pairs, which))
    return {**out, "T_prev_cur": new}


def _refining(step: Callable, a: AdaptConfig, pairs: int | None, stride: int, feedback: bool,
              current: bool = True, task: Task | None = None) -> Callable:
    """`step` whose written poses go through `refine_outputs`: every pair on the first window
    (which writes all N - 1), the newest `pairs` afterwards (the only ones written; None: all).
    With `adapt.refine_depth_flip` (and `refine_mirror_pose`) the refinement holds the mean of
    the step's depth and the mirrored window's (`mirrored_forward` at the new parameters and
    stream state of `task`), and starts from the mean pose; the written depth is the step's.

    With `feedback` the refined poses also go back into the adaptation: `state.prev` keeps the
    latest window's refined poses (`pose_prior` `(1, N - 1, 4, 4)`, `prior_known`), and the
    next window, `stride` frames on, gets those of the pairs it shares as its prior (its first
    N - 1 - stride pairs; its newest are unknown; none with `current=False`). The meta rule's
    D_i is the previous window, whose pairs are then all known (the step keeps the window as D_i
    and this sets its prior).
    """
    @functools.wraps(step)
    def refined(state, window):
        first = state.step == 0
        if feedback:
            buf, known = state.prev["pose_prior"], state.prev["prior_known"]
            eye = jnp.broadcast_to(jnp.eye(4, dtype=buf.dtype), (1, stride, 4, 4))
            window = {**window, "pose_prior": jnp.concatenate([buf[:, stride:], eye], axis=1),
                      "prior_known": jnp.concatenate([known[:, stride:], jnp.zeros((1, stride), known.dtype)], axis=1)
                      * float(current)}
        state, out = step(state, window)
        written = out["depth"]
        if a.refine_depth_flip:  # disparity averaged with the mirrored window's, mirrored back
            depth, pose = mirrored_forward(state.params, state.stream, window, task)
            out = {**out, "depth": 2.0 / (1.0 / written + 1.0 / depth[0, ..., 0])}
            if a.refine_mirror_pose:  # the start pose too: the mean of the two pose vectors
                vec = 0.5 * (matrix_to_pose_vec(out["T_prev_cur"]) + pose[0])
                out = {**out, "T_prev_cur": pose_vec_to_matrix(vec)}
        if pairs is None:
            out = refine_outputs(window, out, a)
        else:  # all on the first window, the newest `pairs` afterwards
            p = out["T_prev_cur"].shape[0]
            out = refine_outputs(window, out, a, which=first | (jnp.arange(p) >= p - pairs))
        out = {**out, "depth": written}
        if feedback:  # this window's refined poses: the newest `stride` now, the older ones earlier
            T = jax.lax.stop_gradient(out["T_prev_cur"])[None]
            T = jnp.where(first, T, jnp.concatenate([window["pose_prior"][:, :-stride], T[:, -stride:]], axis=1))
            finite = jnp.all(jnp.isfinite(T), axis=(-2, -1)).astype(state.prev["prior_known"].dtype)
            prev = {**state.prev, "pose_prior": jnp.where(finite[..., None, None] > 0, T, jnp.eye(4, dtype=T.dtype)),
                    "prior_known": finite}
            state = state._replace(prev=prev)
        return state, out
    return refined


def _check_resolved(a: AdaptConfig) -> None:
    """Refuses `adapt.refine_lateral_zero`, `adapt.loss_lateral_zero` or `adapt.ground_attitude`
    = "kitti", which only `for_sequence` can resolve."""
    for field in VEHICLE_FIELDS:
        if getattr(a, field) == "kitti":
            raise ValueError(f"adapt.{field}='kitti' depends on the sequence: resolve it with "
                             "jaxvo.meta.online.for_sequence(cfg, kind) first")


VEHICLE_FIELDS = ("refine_lateral_zero", "loss_lateral_zero", "ground_attitude")  # the motion model's "kitti" switches


def for_sequence(cfg: Config, kind: str) -> Config:
    """`cfg` for a sequence of `kind` (`Sequence.kind`: "kitti", "tum", "folder", "video"): its
    vehicle's motion model resolved. `adapt.refine_lateral_zero`, `adapt.loss_lateral_zero` and
    `adapt.ground_attitude` = "kitti" become "on" for a KITTI-layout sequence (a car's camera)
    and "off" for the others (`loss_lateral_zero` also with `loss.lateral_zero` False: a handheld
    camera moves sideways); any other config unchanged."""
    a, car = cfg.adapt, kind == "kitti"
    fields = {f: "on" if car else "off" for f in VEHICLE_FIELDS if getattr(a, f) == "kitti"}
    if not fields:
        return cfg
    hand = "loss_lateral_zero" in fields and not car  # a handheld camera: no motion model in the loss either
    return dataclasses.replace(cfg, adapt=dataclasses.replace(a, **fields),
                               loss=dataclasses.replace(cfg.loss, lateral_zero=False) if hand else cfg.loss)


def make_step(graphdef, cfg: Config, *, online: str, first_order: bool = False) -> Callable:
    """The jitted online step of one mode: `step(state, window) -> (state, outputs)`.

    Args:
        graphdef: network structure.
        cfg: configuration (window, stride, beta, learning rates).
        online: 'none', 'naive' (Eq. 2) or 'meta' (Eq. 3).
        first_order: meta only: the first-order meta-gradient instead of the exact one.

    Returns:
        a jitted function of `(OnlineState, {'images' (1, N, H, W, 3), 'K' (1, 3, 3)})`
        returning the new state and `{'T_prev_cur' (N - 1, 4, 4), 'loss' (), 'depth' (N, H, W)
        (network units, from the forward the poses came from), 'update_norm', 'inner_norm',
        'align_drift'}`. The state is donated; the function may be traced only once
        (`chex.assert_max_traces`, counted per returned object); reuse it across sequences of
        the same config to compile once. It is a `jaxvo.aot.Cached`: where the persistent
        cache is enabled, its executable is kept there and a later process loads it without
        tracing.
    """
    check_mode(cfg, online)
    _check_resolved(cfg.adapt)
    cfg = run_time_config(cfg)
    rule = RULES[online]
    if cfg.loss.depth_scale_anchor > 0 and not steps_reference(cfg, online):  # nothing learns from the pull
        cfg = dataclasses.replace(cfg, loss=dataclasses.replace(cfg.loss, depth_scale_anchor=0.0))
    task = Task.bind(graphdef, cfg, beta=feature_beta(cfg), carry_index=adapt_stride(cfg) - 1)
    body = functools.partial(rule.step, task=task, opt=online_optimizer(cfg) if rule.learns else None,
                             alpha=cfg.meta.inner_lr, first_order=bool(first_order) and rule.two_windows,
                             **({"gate": cfg.adapt.gate} if rule.two_windows else {}))
    functools.update_wrapper(body, body.func)
    if cfg.adapt.refine_levels:
        s = adapt_stride(cfg)  # pairs written per window after the first
        body = _refining(body, cfg.adapt, s if s < cfg.model.window_len - 1 else None, s, feeds_back(cfg),
                         current=cfg.adapt.refine_prior_on == "all", task=task)
    # chex counts traces per (definition stack, source, name), fixed when it wraps: a unique name
    # then makes the count per step object, so several steps (modes, configs) may live in one
    # process. The wrapper is renamed afterwards to the mode alone; `aot.cached` then names each
    # compiled program `<mode>-<key of its config sections and shapes>`, on which the persistent
    # compilation cache keys: every step of one mode and config, in this process or another, is
    # the same program and compiles once.
    fo = "/first-order" if first_order and rule.two_windows else ""
    name = f"{rule.step.__name__}[{online}{fo}]"
    body.__name__ = f"{name}/{next(_STEP_IDS)}"
    traced = chex.assert_max_traces(body, n=1)
    traced.__name__ = traced.__qualname__ = name
    # Its executable is also kept under a key of jaxvo's own (mode, config, shapes, source,
    # toolchain), so that a later process loads it without tracing or lowering (`jaxvo.aot`).
    # The step depends on these sections only (Task.bind, online_optimizer, adapt_stride): runs
    # and tests whose configs differ elsewhere (name, train, data) share one program.
    # On CPU the exact meta step compiles with options of its own (`runtime.step_compiler_options`).
    options = step_compiler_options(exact_meta=online == "meta" and not fo)
    parts = {"online": online, "first_order": bool(fo), "compiler_options": options,
             **{k: to_dict(cfg)[k] for k in ("model", "loss", "meta", "adapt")}}
    return aot.cached(traced, name=name, parts=parts, donate_argnums=0, **({"compiler_options": options} if options else {}))


def steps_reference(cfg: Config, online: str) -> bool:
    """Whether a run of rule `online` steps the frozen reference of `adapt.depth_scale_anchor`
    (`make_reference_step`): a rule that learns, with a positive run-time weight. A rule that
    does not learn has nothing to pull, and `make_step` drops the term from its loss."""
    return RULES[online].learns and run_time_config(cfg).loss.depth_scale_anchor > 0


def init_reference_state(source_stats: dict, cfg: Config) -> StreamState:
    """The reference's stream state at the start of a stream (`F_0 = F_s`, zero ConvLSTM), in
    fresh buffers (its step donates it)."""
    return _fresh(initial_state(source_stats, cfg, 1))


def make_reference_step(graphdef, cfg: Config) -> Callable:
    """The reference of `adapt.depth_scale_anchor`: `ref(params, stream, images) -> (stream,
    depth_ref)`, jitted.

    The pretrained network's DepthNet and PoseNet on the window `images` `(1, N, H, W, 3)` with
    the stream state a frozen run carries (`network_forward`; the `none` rule's alignment rate
    and stride), so `depth_ref` `(1, N)`, the log geometric mean of each frame's depth, is that
    of the depth a frozen run of the sequence gives. The stream is donated; a non-finite new one
    keeps the previous one, as the rules do. The run steps it beside its own step
    (`jaxvo.run.adapt`), with theta_0, and each window carries `depth_ref` into the updates' loss.
    """
    cfg = run_time_config(cfg)
    task = Task.bind(graphdef, cfg, beta=feature_beta(cfg), carry_index=adapt_stride(cfg) - 1)

    def _reference(params, stream: StreamState, images: jax.Array):
        out, new = network_forward(params, stream, images, task)
        return _select(_all_finite(new), new, stream), log_scale(out["depth"][0])

    parts = {"online": "reference", **{k: to_dict(cfg)[k] for k in ("model", "meta", "adapt")}}
    return aot.cached(_reference, name="_reference", parts=parts, donate_argnums=1)
