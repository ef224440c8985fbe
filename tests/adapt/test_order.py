"""The online loop against references built without the step function: test-then-train order
(Eq. 2 and Eq. 3 by hand), the stream carry over windows, and the ConvLSTM state per window.

Each reference is written with `task_loss` and `jax.grad` only, and the parameters are updated
by hand with plain SGD (`adapt.optimizer=sgd`, the paper's reading), so a step that read its
poses from the wrong forward, updated before predicting, or dropped the carried state fails.
"""

import dataclasses
import functools
import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxvo import config
from jaxvo.data import load_window, open_sequence
from jaxvo.data.synth import ensure_dataset
from jaxvo.geometry import pose_vec_to_matrix
from jaxvo.meta.online import feature_beta, init_online_state, make_step
from jaxvo.meta.task import Task, initial_state, task_loss
from jaxvo.nets import model

CFG = dataclasses.replace(config.micro(), name="tiny-micro-order")
# Large rates, so that a wrong order of events moves the poses far beyond float noise.
FAST = config.override(CFG, ["adapt.lr=0.05", "meta.inner_lr=0.05", "adapt.stride=1"])
FRAMES, N, WINDOWS = 10, CFG.model.window_len, 4


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = ensure_dataset("town_fog", seqs=["09"], frames=FRAMES, size=(CFG.model.height, CFG.model.width),
                          seed=0, root=tmp_path_factory.mktemp("synth"), workers=1)
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), CFG.model)
    seq = open_sequence("09", data_root=root)
    size = (CFG.model.height, CFG.model.width)

    def window(start, n=N):
        w = load_window(seq, np.arange(start, start + n), size)
        return {"images": jnp.asarray(w["images"])[None], "K": jnp.asarray(w["K"])[None]}

    return types.SimpleNamespace(graphdef=graphdef, params=params, stats=stats, window=window)


def _run(step, state, windows):
    """Runs `step` over `windows`; returns the relative poses `(N - 1, 4, 4)` of each step."""
    out = []
    for w in windows:
        state, o = step(state, w)
        out.append(np.asarray(o["T_prev_cur"]))
    return state, out


def _loss_fn(world, cfg):
    task = Task.bind(world.graphdef, cfg, beta=feature_beta(cfg), carry_index=config.adapt_stride(cfg) - 1)
    return jax.jit(functools.partial(task_loss, task=task)), jax.jit(jax.grad(functools.partial(task_loss, task=task), has_aux=True))


def _sgd(params, grads, lr):
    return jax.tree.map(lambda p, g: p - lr * g, params, grads)


@pytest.fixture(scope="module")
def frozen(world):
    step = make_step(world.graphdef, FAST, online="none")
    state = init_online_state(world.params, world.stats, FAST, online="none")
    return _run(step, state, [world.window(k) for k in range(WINDOWS)])[1]


def test_naive_is_test_then_train_by_hand(world, frozen):
    """Eq. 2 in causal order: the poses of W_k come from theta_k, which has learnt from W_0..W_{k-1}
    only; theta_{k+1} = theta_k - lr grad L(theta_k, W_k). Planted bug caught: poses from a
    forward after the update (the loop then differs from the reference from W_0 on)."""
    step = make_step(world.graphdef, FAST, online="naive")
    state = init_online_state(world.params, world.stats, FAST, online="naive")
    _, got = _run(step, state, [world.window(k) for k in range(WINDOWS)])
    np.testing.assert_allclose(got[0], frozen[0], atol=1e-6)  # the first window: a frozen forward

    _, grad = _loss_fn(world, FAST)
    theta, stream = world.params, initial_state(world.stats, FAST, 1)
    for k in range(WINDOWS):
        g, aux = grad(theta, stream, world.window(k))
        np.testing.assert_allclose(got[k], np.asarray(pose_vec_to_matrix(aux["pose"][0])), atol=2e-5,
                                   err_msg=f"window {k}")
        theta, stream = _sgd(theta, g, FAST.adapt.lr), aux["state"]
    assert not np.allclose(got[-1], frozen[-1], atol=1e-4)  # the updates did move the estimate


def test_meta_is_eq3_in_order_by_hand(world, frozen):
    """Eq. 3 at run time, first-order: with D_i = W_{k-1}, D_{i+1} = W_k, the poses of W_k come
    from theta' = theta_k - alpha grad L(theta_k, S, D_i) on the state after D_i, and theta_{k+1}
    = theta_k - lr grad L(theta', S_{i+1}, D_{i+1}). Planted bugs caught: poses read from the
    inner forward at theta_k, D_{i+1} = D_i, the inner step's sign flipped."""
    step = make_step(world.graphdef, FAST, online="meta", first_order=True)
    state = init_online_state(world.params, world.stats, FAST, online="meta")
    _, got = _run(step, state, [world.window(k) for k in range(WINDOWS)])
    np.testing.assert_allclose(got[0], frozen[0], atol=1e-6)  # the first window: no update, a plain forward

    _, grad = _loss_fn(world, FAST)
    alpha, lr = FAST.meta.inner_lr, FAST.adapt.lr
    theta, stream_before_prev = world.params, initial_state(world.stats, FAST, 1)
    for k in range(1, WINDOWS):
        g_inner, aux_inner = grad(theta, stream_before_prev, world.window(k - 1))
        adapted = _sgd(theta, g_inner, alpha)
        g_outer, aux_outer = grad(adapted, aux_inner["state"], world.window(k))
        np.testing.assert_allclose(got[k], np.asarray(pose_vec_to_matrix(aux_outer["pose"][0])), atol=2e-5,
                                   err_msg=f"window {k}")
        theta = _sgd(theta, g_outer, lr)
        stream_before_prev = aux_inner["state"]
    assert not np.allclose(got[-1], frozen[-1], atol=1e-4)


def _long_scan_state(world, cfg, windows, stride):
    """The stream state after `windows` windows `stride` apart, from one forward over all their
    frames as a single window, handed over after frame `windows * stride - 1`."""
    frames = (windows - 1) * stride + N
    task = Task.bind(world.graphdef, cfg, beta=feature_beta(cfg), carry_index=windows * stride - 1)
    _, aux = jax.jit(functools.partial(task_loss, task=task))(world.params, initial_state(world.stats, cfg, 1),
                                                         world.window(0, frames))
    return aux["state"]


@pytest.mark.parametrize("stride", [1, 2])
def test_stream_carry_equals_one_long_scan(world, stride):
    """`lstm_state=stream`, `align=frame`: a frozen run with stride s hands over the ConvLSTM carry
    and the aligned statistics after frame s - 1 of each window, so after K windows its state is
    that of one long scan over the sequence at frame K s - 1. Planted bugs caught: a dropped cell
    state (carry not threaded), the hand-over after the last frame instead of frame s - 1."""
    cfg = config.override(CFG, ["meta.lstm_state=stream", "meta.align=frame", f"adapt.stride={stride}"])
    k = 3
    step = make_step(world.graphdef, cfg, online="none")
    state = init_online_state(world.params, world.stats, cfg, online="none")
    state, _ = _run(step, state, [world.window(i * stride) for i in range(k)])
    expected = _long_scan_state(world, cfg, k, stride)
    for got, want in zip(jax.tree.leaves(state.stream), jax.tree.leaves(expected)):
        np.testing.assert_allclose(np.asarray(got), np.asarray(want), rtol=1e-4, atol=1e-5)
    assert float(jnp.max(jnp.abs(state.stream.carry["depth"].c))) > 0  # the carry is really there


def test_window_lstm_state_restarts_every_window(world):
    """`lstm_state=window` (the default): every window starts the ConvLSTM from zero, as in
    pretraining, so a frozen run's poses of W_k equal a forward on W_k from a zero carry with the
    carried statistics; the stream's carry stays zero."""
    cfg = config.override(CFG, ["adapt.stride=1"])
    assert cfg.meta.lstm_state == "window"
    step = make_step(world.graphdef, cfg, online="none")
    state = init_online_state(world.params, world.stats, cfg, online="none")
    loss, _ = _loss_fn(world, cfg)
    stream = initial_state(world.stats, cfg, 1)
    for k in range(WINDOWS):
        state, out = step(state, world.window(k))
        _, aux = loss(world.params, stream._replace(carry=model.init_carry(cfg.model, 1)), world.window(k))
        np.testing.assert_allclose(np.asarray(out["T_prev_cur"]), np.asarray(pose_vec_to_matrix(aux["pose"][0])),
                                   atol=1e-6)
        stream = aux["state"]
    assert all(float(jnp.max(jnp.abs(x))) == 0.0 for x in jax.tree.leaves(state.stream.carry))
    assert float(out["align_drift"]) > 0  # beta = 0.5: F_s pulls the statistics away from the window's


def test_alignment_off_is_beta_one_and_forgets_the_statistics(world):
    """`meta.feature_align=False` runs beta = 1: with per-window statistics, each window is
    normalised by its own statistics alone, so the poses do not depend on the carried ones."""
    cfg = config.override(CFG, ["meta.feature_align=False", "adapt.stride=1"])
    assert feature_beta(cfg) == 1.0
    step = make_step(world.graphdef, cfg, online="none")
    state = init_online_state(world.params, world.stats, cfg, online="none")
    loss, _ = _loss_fn(world, cfg)
    odd = {k: v._replace(mean=v.mean + 3.0, var=v.var * 5.0) for k, v in initial_state(world.stats, cfg, 1).stats.items()}
    for k in range(WINDOWS):
        state, out = step(state, world.window(k))
        _, aux = loss(world.params, initial_state(world.stats, cfg, 1)._replace(stats=odd), world.window(k))
        np.testing.assert_allclose(np.asarray(out["T_prev_cur"]), np.asarray(pose_vec_to_matrix(aux["pose"][0])),
                                   atol=1e-6)
        assert abs(float(out["align_drift"])) < 1e-4  # beta = 1: plain LN over the window
