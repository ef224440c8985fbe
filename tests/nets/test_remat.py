"""The structure switches that must not change the function: `model.remat` (the
rematerialised encoders) and `model.lstm_unroll` (the ConvLSTM's scan as straight-line code)
give the same meta-loss and exact meta-gradient (first and second order), and really change
the program."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax import enable_x64

from jaxvo import config
from jaxvo.meta import Task, initial_state, meta_value_and_grad, naive_value_and_grad
from jaxvo.nets import model
from jaxvo.nets.remat import run_encoder

# Two encoder levels with the ConvLSTM, one loss scale, no MaskNet: the smallest network whose
# encoders hold every kind of layer, so that the two exact meta steps compile in seconds.
MICRO = config.override(config.tiny(), [
    "model.height=16", "model.width=32", "model.depth_channels=(2, 4)", "model.depth_kernels=(3, 3)",
    "model.pose_channels=(2, 4)", "model.pose_kernels=(3, 3)", "model.pose_hidden=4", "model.num_scales=1",
    "loss.use_mask=False"])


VARIANTS = {"plain": ("none", False), "remat": ("encoders", False), "unrolled": ("none", True)}


def _problem(remat, unroll):
    cfg = dataclasses.replace(MICRO, model=dataclasses.replace(MICRO.model, remat=remat, lstm_unroll=unroll))
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), cfg.model)
    to64 = lambda t: jax.tree.map(lambda x: jnp.asarray(x, jnp.float64), t)  # noqa: E731
    m = cfg.model
    frames = jax.random.uniform(jax.random.PRNGKey(1), (1, m.window_len + 1, m.height, m.width, 3), jnp.float64)
    K = jnp.asarray([[[20.0, 0, 15.5], [0, 20.0, 7.5], [0, 0, 1]]], jnp.float64)
    d_i, d_next = {"images": frames[:, :-1], "K": K}, {"images": frames[:, 1:], "K": K}
    task = Task.bind(graphdef, cfg, beta=0.5, carry_index=0)
    return to64(params), to64(initial_state(stats, cfg, 1)), d_i, d_next, task


@pytest.fixture(scope="module")
def results():
    out = {}
    with enable_x64():
        for name, (remat, unroll) in VARIANTS.items():
            params, state, d_i, d_next, task = _problem(remat, unroll)
            exact = jax.jit(lambda p, s, a, b, task=task: meta_value_and_grad(p, s, a, b, task, alpha=0.5, first_order=False))
            (meta, _), grads = exact(params, state, d_i, d_next)
            jaxpr = jax.make_jaxpr(lambda p, s, d, task=task: naive_value_and_grad(p, s, d, task))(params, state, d_i)
            out[name] = (float(meta), jax.tree.map(np.asarray, grads), str(jaxpr))
    return out


@pytest.mark.parametrize("variant", ["remat", "unrolled"])
def test_exact_meta_gradient_is_unchanged(results, variant):
    """The exact meta-gradient differentiates through the inner gradient (Hessian-vector
    products): the recomputation and the unrolled scan must be right in first and second order."""
    (m0, g0, _), (m1, g1, _) = results["plain"], results[variant]
    np.testing.assert_allclose(m1, m0, rtol=1e-12)
    assert max(float(np.max(np.abs(x))) for x in jax.tree.leaves(g0)) > 0
    for a, b in zip(jax.tree.leaves(g0), jax.tree.leaves(g1)):
        np.testing.assert_allclose(b, a, rtol=1e-8, atol=1e-12)


def test_encoders_run_under_checkpoint_only_when_asked(results):
    assert "checkpoint" in results["remat"][2] or "remat" in results["remat"][2]
    assert "checkpoint" not in results["plain"][2] and "remat" not in results["plain"][2]


def test_the_conv_lstm_scan_is_unrolled_only_when_asked(results):
    n = MICRO.model.window_len
    assert f"unroll={n}" in results["unrolled"][2] and f"unroll={n}" not in results["plain"][2]
    assert "unroll=1" in results["plain"][2]


def test_unknown_policy_is_a_clear_error():
    with pytest.raises(ValueError, match="model.remat='all'"):
        run_encoder(lambda x, ctx, s: x, jnp.ones(2), None, None, "all")
    with pytest.raises(ValueError, match="model.remat='all'"):
        config.override(config.tiny(), ["model.remat=all"])
