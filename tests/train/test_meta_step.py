"""One `objective=meta` pretraining step against a hand update (task_loss + jax.grad + NumPy Adam).

The reference is written from the paper's description (section 5.1, Eq. 3), not from
`pretrain.step_fn`:

* the batch of `N + stride` frames splits into `D_i = frames[:N]` and
  `D_{i+1} = frames[stride:stride + N]`;
* the inner rate alpha and the outer rate are both `base * 0.5 ** (step // lr_halve_every)`;
  the step is taken past a halving boundary (state.step and the optimizer's counts set there,
  as in a run that reached that step);
* PyTorch `Adam(weight_decay=wd)`: coupled L2, `g <- g + wd * theta` *before* the moments.

The step uses the first-order meta-gradient (`meta.first_order=True`), whose hand form needs only
`jax.grad` of `task_loss` at the adapted parameters; the exact meta-gradient is checked against
finite differences of the hand-built Eq. 3 in tests/meta/test_objective.py. The rates and the
decay are exaggerated (alpha 0.5, wd 0.05) so that each of them visibly changes the update.
"""

from __future__ import annotations

import cv2
import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from jaxvo.config import override, tiny
from jaxvo.meta import Task, initial_state, task_loss
from jaxvo.train import pretrain
from jaxvo.train import state as state_lib

STRIDE, HALVE, STEP = 2, 3, 4  # step 4 with halving every 3: one halving behind, 0.5x rates
LR, ALPHA, WD, B1, B2, EPS = 1e-2, 0.5, 0.05, 0.9, 0.99, 1e-8

# A micro network (16x32, 2-channel layers, one loss scale): the reference and the step are
# compared leaf by leaf, which needs every kind of layer, not a large one.
CFG = override(tiny(), [
    "model.height=16", "model.width=32", "model.depth_channels=(2, 4)", "model.depth_kernels=(3, 3)",
    "model.pose_channels=(2, 4)", "model.pose_kernels=(3, 3)", "model.pose_hidden=4",
    "model.mask_channels=(2, 4)", "model.mask_kernels=(3, 3)", "model.num_scales=1",
    "train.objective=meta", "meta.first_order=True", f"train.stride={STRIDE}",
    f"train.lr_halve_every={HALVE}", f"train.lr={LR}", f"meta.inner_lr={ALPHA}",
    f"train.weight_decay={WD}", f"train.adam_b1={B1}", f"train.adam_b2={B2}",
])


def _batch(cfg):
    m = cfg.model
    n = m.window_len + cfg.train.stride
    rng = np.random.default_rng(3)
    out = []
    for b in range(cfg.train.batch_size):
        base = cv2.GaussianBlur(rng.random((m.height + 4 * n, m.width + 4 * n, 3)).astype(np.float32), (7, 7), 2.0)
        out.append([base[2 * i:2 * i + m.height, 3 * i:3 * i + m.width] for i in range(n)])
    f = 0.5 * m.width
    K = np.tile(np.array([[f, 0, (m.width - 1) / 2], [0, f, (m.height - 1) / 2], [0, 0, 1]], np.float32),
                (cfg.train.batch_size, 1, 1))
    return {"images": jnp.asarray(np.array(out)), "K": jnp.asarray(K)}


def _find(opt_state, cls):
    """The element of the optax chain state of type `cls` (wherever the chain puts it)."""
    (found,) = [x for x in opt_state if isinstance(x, cls)]
    return found


def _state_at_step(cfg):
    """A fresh state moved to step STEP: random Adam moments, counts at STEP (as a run there has)."""
    graphdef, st = state_lib.create(cfg)
    rng = np.random.default_rng(1)
    leaves, tree = jax.tree.flatten(st.params)
    mu = jax.tree.unflatten(tree, [jnp.asarray(1e-3 * rng.standard_normal(x.shape), x.dtype) for x in leaves])
    nu = jax.tree.unflatten(tree, [jnp.asarray(1e-5 * rng.random(x.shape), x.dtype) for x in leaves])
    count = jnp.asarray(STEP, jnp.int32)
    opt_state = tuple(x._replace(count=count, mu=mu, nu=nu) if isinstance(x, optax.ScaleByAdamState)
                      else x._replace(count=count) if isinstance(x, optax.ScaleByScheduleState) else x
                      for x in st.opt_state)
    return graphdef, st._replace(opt_state=opt_state, step=count)


def _hand_update(st, batch, graphdef, cfg):
    """The reference step: split, halved rates, first-order Eq. 3 gradient, coupled-L2 Adam in NumPy."""
    n = cfg.model.window_len
    d_i = {"images": batch["images"][:, :n], "K": batch["K"]}
    d_next = {"images": batch["images"][:, STRIDE:STRIDE + n], "K": batch["K"]}
    factor = 0.5 ** (STEP // HALVE)
    alpha, lr = ALPHA * factor, LR * factor
    task = Task.bind(graphdef, cfg, beta=1.0, carry_index=STRIDE - 1)

    @jax.jit
    def grads(params, source_stats, d_i, d_next):  # data as arguments: no constant folding of the SSIM filters
        stream = initial_state(source_stats, cfg, d_i["images"].shape[0])
        (inner_loss, inner_aux), g_in = jax.value_and_grad(task_loss, has_aux=True)(params, stream, d_i, task)
        adapted = jax.tree.map(lambda p, g: p - alpha * g, params, g_in)
        outer_loss, g = jax.value_and_grad(lambda q: task_loss(q, inner_aux["state"], d_next, task)[0])(adapted)
        return inner_loss, outer_loss, g

    inner_loss, outer_loss, g = grads(st.params, st.source_stats, d_i, d_next)

    adam = _find(st.opt_state, optax.ScaleByAdamState)
    t = STEP + 1
    new_p, new_mu, new_nu = [], [], []
    for p, gi, m, v in zip(*(jax.tree.leaves(x) for x in (st.params, g, adam.mu, adam.nu))):
        p, gi, m, v = (np.asarray(x, np.float64) for x in (p, gi, m, v))
        gi = gi + WD * p  # coupled L2: the decay joins the gradient before the moments
        m = B1 * m + (1 - B1) * gi
        v = B2 * v + (1 - B2) * gi**2
        m_hat, v_hat = m / (1 - B1**t), v / (1 - B2**t)
        new_p.append(p - lr * m_hat / (np.sqrt(v_hat) + EPS))
        new_mu.append(m)
        new_nu.append(v)
    tree = jax.tree.structure(st.params)
    return {"params": jax.tree.unflatten(tree, new_p), "mu": jax.tree.unflatten(tree, new_mu),
            "nu": jax.tree.unflatten(tree, new_nu), "loss": float(outer_loss), "inner_loss": float(inner_loss),
            "alpha": alpha, "lr": lr, "grad": g}


@pytest.fixture(scope="module")
def stepped():
    cfg = pretrain.step_config(CFG)
    graphdef, st = _state_at_step(CFG)
    batch = _batch(CFG)
    ref = _hand_update(st, batch, graphdef, cfg)
    before = jax.device_get(st)
    new, metrics = pretrain.train_step(jax.tree.map(jnp.copy, st), batch, cfg=cfg, graphdef=graphdef)
    return before, jax.device_get(new), jax.device_get(metrics), ref


def _close(a, b, rtol, atol):
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_allclose(np.asarray(x, np.float64), y, rtol=rtol, atol=atol)


def test_rates_are_halved_past_the_boundary(stepped):
    _, new, metrics, ref = stepped
    np.testing.assert_allclose(float(metrics["alpha"]), ALPHA / 2, rtol=1e-7)
    np.testing.assert_allclose(float(metrics["lr"]), LR / 2, rtol=1e-7)
    assert int(new.step) == STEP + 1 and int(metrics["skipped"]) == 0


def test_losses_are_the_hand_split_windows(stepped):
    _, _, metrics, ref = stepped
    np.testing.assert_allclose(float(metrics["inner_loss"]), ref["inner_loss"], rtol=1e-5)
    np.testing.assert_allclose(float(metrics["loss"]), ref["loss"], rtol=1e-5)


def test_adam_moments_hold_the_first_order_meta_gradient_with_coupled_decay(stepped):
    """mu' - b1 mu = (1 - b1)(g + wd theta): the gradient at theta' of D_{i+1} (after the halved
    inner step on D_i), with the decay added before the moments."""
    before, new, _, ref = stepped
    adam = _find(new.opt_state, optax.ScaleByAdamState)
    _close(adam.mu, ref["mu"], rtol=2e-3, atol=1e-7)
    _close(adam.nu, ref["nu"], rtol=2e-3, atol=1e-10)
    assert int(adam.count) == STEP + 1


def test_parameters_are_the_hand_adam_update(stepped):
    before, new, _, ref = stepped
    _close(new.params, ref["params"], rtol=1e-5, atol=2e-6)
    # The update is not negligible at this tolerance: every leaf moved by ~lr / 2.
    moved = max(float(np.max(np.abs(np.asarray(a) - np.asarray(b))))
                for a, b in zip(jax.tree.leaves(new.params), jax.tree.leaves(before.params)))
    assert moved > 1e-3
