"""The meta-objective (Eq. 3) against a hand-built one, finite differences, single trace.

The reference objective `_hand_objective` is written here from `task_loss` and `jax.grad`
alone (not from `meta_loss` or its aux):

    theta' = theta - alpha grad_theta L(theta, S_i, D_i),   S_{i+1} = state after D_i,
    f(theta) = L(theta', S_{i+1}, D_{i+1}).

`meta_loss`'s value must equal f, its first-order gradient must equal grad L at theta' with
S_{i+1} held constant, and its exact gradient must equal central finite differences of f.
"""

import dataclasses
import functools

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax import enable_x64

from jaxvo import config
from jaxvo.meta import Task, initial_state, meta_value_and_grad, naive_value_and_grad, task_loss
from jaxvo.nets import model

# A micro network: the smallest that still has every part (ConvLSTM, aligned LN, mask), at one
# loss scale. The multi-scale loss is a sum over scales, checked in tests/losses; a second scale
# here would double every compile of this module (107 -> 57 s for the exact step).
MICRO = dataclasses.replace(config.micro(), name="tiny")
ALPHA = 0.5  # large enough that the second-order term is visible at these gradient sizes


def _windows(dtype, b=1):
    m = MICRO.model
    rng = np.random.default_rng(0)
    import cv2

    base = rng.random((m.height + 8, m.width + 16, 3)).astype(np.float32)
    base = cv2.GaussianBlur(base, (5, 5), 1.5)
    frames = np.stack([base[i:i + m.height, 2 * i:2 * i + m.width] for i in range(m.window_len + 1)])
    K = np.broadcast_to(np.array([[20.0, 0, 15.5], [0, 20.0, 7.5], [0, 0, 1]]), (b, 3, 3))
    d_i = {"images": jnp.asarray(np.broadcast_to(frames[:-1], (b,) + frames[:-1].shape), dtype),
           "K": jnp.asarray(K, dtype)}
    d_next = {"images": jnp.asarray(np.broadcast_to(frames[1:], (b,) + frames[1:].shape), dtype),
              "K": jnp.asarray(K, dtype)}
    return d_i, d_next


def _hand_objective(params, state, d_i, d_next, task, *, alpha):
    """`(f(theta), theta', S_{i+1})` of Eq. 3, built from `task_loss` and `jax.grad` only."""
    inner = lambda p: task_loss(p, state, d_i, task)
    g = jax.grad(lambda p: inner(p)[0])(params)
    mid_state = inner(params)[1]["state"]
    adapted = jax.tree.map(lambda p, gi: p - alpha * gi, params, g)
    return task_loss(adapted, mid_state, d_next, task)[0], adapted, mid_state


@functools.cache
def _f64_problem():
    cfg = MICRO
    with enable_x64():
        graphdef, params, stats = model.init(jax.random.PRNGKey(0), cfg.model)
        params = jax.tree.map(lambda x: jnp.asarray(x, jnp.float64), params)
        stats = jax.tree.map(lambda x: jnp.asarray(x, jnp.float64), stats)
        state = initial_state(stats, cfg, 1)
        state = jax.tree.map(lambda x: jnp.asarray(x, jnp.float64), state)
        d_i, d_next = _windows(jnp.float64)
        task = Task.bind(graphdef, cfg, beta=0.5, carry_index=0)
        # The reference: the hand-built objective, not meta_loss itself. Data and state are
        # arguments of the jitted functions, not captured constants: XLA would constant-fold
        # the SSIM filters over captured images, which makes the compile many times slower.
        hand_jit = jax.jit(lambda p, s, a, b: _hand_objective(p, s, a, b, task, alpha=ALPHA))
        hand = lambda p: hand_jit(p, state, d_i, d_next)
        value = lambda p: hand(p)[0]
        # The exact step is traced once for the module, whatever parameters and data it is
        # given (chex counts traces per code object, so the first-order one has its own).
        exact = chex.assert_max_traces(
            lambda p, s, a, b: meta_value_and_grad(p, s, a, b, task, alpha=ALPHA, first_order=False), n=1)
        grad_jit = {False: jax.jit(exact),
                    True: jax.jit(lambda p, s, a, b: meta_value_and_grad(p, s, a, b, task, alpha=ALPHA, first_order=True))}
        # grads[fo](params) on the module's state and windows, or on others given after it.
        grads = {fo: (lambda p, s=state, a=d_i, b=d_next, fo=fo: grad_jit[fo](p, s, a, b)) for fo in (False, True)}
        return params, state, d_i, d_next, task, value, grads, hand


@pytest.fixture(scope="module")
def f64_problem():
    return _f64_problem()


def _random_direction(params, seed):
    leaves, tree = jax.tree.flatten(params)
    keys = jax.random.split(jax.random.PRNGKey(seed), len(leaves))
    v = [jax.random.normal(k, x.shape, x.dtype) for k, x in zip(keys, leaves)]
    norm = jnp.sqrt(sum(jnp.sum(x**2) for x in v))
    return jax.tree.unflatten(tree, [x / norm for x in v])


def _dot(a, b):
    return float(sum(jnp.sum(x * y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b))))


def test_exact_meta_gradient_matches_central_finite_differences(f64_problem):
    """The exact meta-gradient is the derivative of the hand-built f (central differences).

    The network (with its ConvLSTM) is the case that XLA:CPU (jax 0.10.2) miscompiled when the
    exact meta-gradient was taken reverse-over-reverse (1 % off finite differences, while the
    same jaxpr run op by op was right); meta_loss now differentiates the inner update with
    reverse-over-forward Hessian-vector products, and this is the regression test."""
    params, _, _, _, _, value, grads, _ = f64_problem
    with enable_x64():
        (_, _), g = grads[False](params)
        # f is piecewise smooth (|.|, clips, floor of bilinear sampling, validity masks): a
        # step of 1e-6 along a unit direction moves each sampling coordinate by far less
        # than its distance to the next pixel-grid kink at these points.
        eps = 1e-6
        for seed in range(2):
            v = _random_direction(params, seed)
            plus = value(jax.tree.map(lambda p, d: p + eps * d, params, v))
            minus = value(jax.tree.map(lambda p, d: p - eps * d, params, v))
            fd = float(plus - minus) / (2 * eps)
            np.testing.assert_allclose(_dot(g, v), fd, rtol=2e-4, atol=1e-9)


def test_meta_loss_value_is_hand_built_objective(f64_problem):
    """`meta_loss`'s value and aux, through the compiled exact meta step (its value_and_grad)."""
    params, state, d_i, d_next, task, _, grads, hand = f64_problem
    with enable_x64():
        (loss, aux), _ = grads[False](params)
        f, adapted, mid_state = hand(params)
        np.testing.assert_allclose(float(loss), float(f), rtol=1e-12)
        chex.assert_trees_all_close(aux["adapted"], adapted, rtol=1e-10, atol=1e-14)
        chex.assert_trees_all_close(aux["inner"]["state"], mid_state, rtol=1e-10, atol=1e-14)
        # The data are such that using D_i for D_{i+1} or skipping the inner step changes f.
        assert abs(float(task_loss(adapted, mid_state, d_i, task)[0]) - float(f)) > 1e-6
        assert abs(float(task_loss(params, mid_state, d_next, task)[0]) - float(f)) > 1e-6


def test_first_order_gradient_is_outer_gradient_at_hand_built_adapted_parameters(f64_problem):
    """First-order MAML: grad_theta' L(theta', S_{i+1}, D_{i+1}) at the hand-built theta', with the
    inner gradient and S_{i+1} stopped (constants)."""
    params, state, d_i, d_next, task, _, grads, hand = f64_problem
    with enable_x64():
        (l_fo, _), g_fo = grads[True](params)
        f, adapted, mid_state = hand(params)
        g_outer = jax.jit(jax.grad(lambda q, s, b: task_loss(q, s, b, task)[0]))(adapted, mid_state, d_next)
        np.testing.assert_allclose(float(l_fo), float(f), rtol=1e-12)
        chex.assert_trees_all_close(g_fo, g_outer, rtol=1e-8, atol=1e-12)
        # The same gradient as a two-step scan (what online adaptation compiles), and its aux.
        scanned = jax.jit(lambda p, s, a, b: meta_value_and_grad(p, s, a, b, task, alpha=ALPHA, first_order=True,
                                                                 scan=True))
        (l_scan, aux), g_scan = scanned(params, state, d_i, d_next)
        np.testing.assert_allclose(float(l_scan), float(f), rtol=1e-12)
        chex.assert_trees_all_close(g_scan, g_outer, rtol=1e-8, atol=1e-12)
        chex.assert_trees_all_close(aux["adapted"], adapted, rtol=1e-10, atol=1e-14)
        chex.assert_trees_all_close(aux["inner"]["state"], mid_state, rtol=1e-10, atol=1e-14)
        # every aux entry (inner loss, both windows' poses, depths, states, terms) as the unrolled program's
        (_, aux_unrolled), _ = grads[True](params)
        chex.assert_trees_all_close(aux, aux_unrolled, rtol=1e-9, atol=1e-12)


def test_exact_and_first_order_differ_for_a_nonlinear_model(f64_problem):
    params, _, _, _, _, value, grads, _ = f64_problem
    with enable_x64():
        (_, _), g_ex = grads[False](params)
        (l_fo, _), g_fo = grads[True](params)
        np.testing.assert_allclose(l_fo, value(params), rtol=1e-12)  # same objective value
        diff = np.sqrt(sum(float(jnp.sum((a - b) ** 2)) for a, b in zip(jax.tree.leaves(g_ex), jax.tree.leaves(g_fo))))
        norm = np.sqrt(sum(float(jnp.sum(a**2)) for a in jax.tree.leaves(g_ex)))
        assert diff > 1e-4 * norm


def test_meta_step_traces_once_and_gradients_are_finite(f64_problem):
    """The module's exact meta step, called on other parameters, states and windows, is not
    retraced (`chex.assert_max_traces(n=1)` in `_f64_problem`). Float32 finiteness of the exact
    step: tests/adapt/test_online.py (meta online, exact)."""
    params, state, d_i, d_next, _, _, grads, _ = f64_problem
    step = grads[False]
    with enable_x64():
        for seed in range(3):
            d = {**d_i, "images": jnp.clip(d_i["images"] + 0.01 * seed, 0, 1)}
            (loss, aux), g = step(params, state, d, d_next)
            assert np.isfinite(float(loss))
            assert all(bool(jnp.all(jnp.isfinite(x))) for x in jax.tree.leaves(g))
            params = jax.tree.map(lambda p, gi: p - 1e-4 * gi, params, g)
            state = aux["inner"]["state"]


def test_naive_gradient_is_gradient_of_window_loss():
    graphdef, params, stats = model.init(jax.random.PRNGKey(2), MICRO.model)
    state = initial_state(stats, MICRO, 1)
    d_i, _ = _windows(jnp.float32)
    task = Task.bind(graphdef, MICRO, beta=0.5, carry_index=0)
    (loss, aux), g = jax.jit(functools.partial(naive_value_and_grad, task=task))(params, state, d_i)
    # The reference: jax.grad of task_loss itself (one compile for value and gradient).
    (ref_loss, ref_aux), ref_g = jax.jit(jax.value_and_grad(
        lambda p, s, a: task_loss(p, s, a, task), has_aux=True))(params, state, d_i)
    assert np.isfinite(float(loss)) and float(loss) > 0
    np.testing.assert_allclose(float(loss), float(ref_loss), rtol=1e-6)
    assert aux["pose"].shape == (1, MICRO.model.window_len - 1, 6)
    np.testing.assert_allclose(aux["pose"], ref_aux["pose"], rtol=1e-5, atol=1e-7)
    chex.assert_trees_all_close(g, ref_g, rtol=1e-4, atol=1e-8)
    assert max(float(jnp.max(jnp.abs(x))) for x in jax.tree.leaves(g)) > 1e-6  # not a zero gradient
