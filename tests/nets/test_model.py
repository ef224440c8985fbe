"""Network shapes, ranges, ConvLSTM scan, feature alignment and statelessness."""

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import nnx

from jaxvo import config
from jaxvo.nets import feature_align as fa
from jaxvo.nets import model
from jaxvo.nets.conv_lstm import ConvLSTM, zeros_state

CFG = config.tiny().model
B = 2


@pytest.fixture(scope="module")
def net():
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), CFG)
    frames = jax.random.uniform(jax.random.PRNGKey(1), (B, CFG.window, CFG.height, CFG.width, 3))
    run = jax.jit(functools.partial(model.apply, graphdef, carry_index=0))
    return graphdef, params, stats, frames, run


def test_output_shapes_and_ranges(net):
    _, params, stats, frames, run = net
    out, new_stats, carry = run(params, fa.stream_stats(stats, B), frames, model.init_carry(CFG, B), beta=0.5)
    n, h, w = CFG.window, CFG.height, CFG.width
    assert len(out["depth"]) == CFG.num_scales
    for s, (d, disp) in enumerate(zip(out["depth"], out["disp"])):
        assert d.shape == (B, n, -(-h // 2**s), -(-w // 2**s), 1)
        assert float(d.min()) >= CFG.min_depth * 0.999 and float(d.max()) <= CFG.max_depth * 1.001
        np.testing.assert_allclose(d * disp, 1.0, rtol=1e-5)
    assert out["pose"].shape == (B, n - 1, 6)
    assert set(new_stats) == set(stats) and all(v.mean.shape == (B,) for v in new_stats.values())
    assert carry["depth"].h.shape[0] == B
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in jax.tree.leaves((out, new_stats, carry)))


def test_apply_is_pure_same_inputs_same_outputs(net):
    _, params, stats, frames, run = net
    before = jax.tree.map(np.asarray, params)
    s0, c0 = fa.stream_stats(stats, B), model.init_carry(CFG, B)
    a = run(params, s0, frames, c0, beta=0.5)
    b = run(params, s0, frames, c0, beta=0.5)
    chex_equal = jax.tree.map(lambda x, y: np.array_equal(np.asarray(x), np.asarray(y)), a, b)
    assert all(jax.tree.leaves(chex_equal))
    assert all(jax.tree.leaves(jax.tree.map(lambda x, y: np.array_equal(x, np.asarray(y)), before, params)))


def test_carry_and_stats_change_the_prediction(net):
    _, params, stats, frames, run = net
    s0, c0 = fa.stream_stats(stats, B), model.init_carry(CFG, B)
    out0, s1, c1 = run(params, s0, frames, c0, beta=0.5)
    out_carry, _, _ = run(params, s0, frames, c1, beta=0.5)
    out_stats, _, _ = run(params, s1, frames, c0, beta=0.5)
    assert not np.allclose(out0["pose"], out_carry["pose"])
    assert not np.allclose(out0["pose"], out_stats["pose"])


def test_conv_lstm_scan_equals_unrolled_loop():
    cell = ConvLSTM(4, 3, rngs=nnx.Rngs(0))
    x = jax.random.normal(jax.random.PRNGKey(2), (2, 5, 6, 7, 4))
    state = zeros_state(2, 6, 7, 4)
    hs, carried = cell(x, state, carry_index=2)
    s, loop_h = state, []
    for t in range(5):
        s, h = cell.step(s, x[:, t])
        loop_h.append(h)
        if t == 2:
            expected_carry = s
    np.testing.assert_allclose(hs, jnp.stack(loop_h, 1), atol=1e-6)
    np.testing.assert_allclose(carried.h, expected_carry.h, atol=1e-6)
    np.testing.assert_allclose(carried.c, expected_carry.c, atol=1e-6)


def _norm_case():
    x = 3.0 + 2.0 * jax.random.normal(jax.random.PRNGKey(3), (2, 4, 5, 6, 3))
    norm = fa.AlignedNorm(3, "n")
    norm.scale[...] = jnp.array([1.0, 2.0, 0.5])
    norm.bias[...] = jnp.array([0.0, 1.0, -1.0])
    prev = fa.FeatureStats(jnp.array([0.5, -1.0]), jnp.array([2.0, 0.3]))
    return x, norm, prev


def test_feature_alignment_beta_one_is_plain_layer_norm():
    x, norm, prev = _norm_case()
    tape = fa.StatsTape({"n": prev}, 1.0, 1)
    y = norm(x, tape)
    mu = x.mean(axis=(2, 3, 4), keepdims=True)
    var = x.var(axis=(2, 3, 4), keepdims=True)
    expected = (x - mu) / jnp.sqrt(var + 1e-5) * norm.scale[...] + norm.bias[...]
    np.testing.assert_allclose(y, expected, atol=1e-5)
    np.testing.assert_allclose(tape.stats_out["n"].mean, mu[:, 1, 0, 0, 0], atol=1e-5)


def test_feature_alignment_beta_zero_keeps_source_statistics():
    x, norm, prev = _norm_case()
    tape = fa.StatsTape({"n": prev}, 0.0, 2)
    y = norm(x, tape)
    expand = (slice(None), None, None, None, None)
    expected = (x - prev.mean[expand]) / jnp.sqrt(prev.var[expand] + 1e-5) * norm.scale[...] + norm.bias[...]
    np.testing.assert_allclose(y, expected, atol=1e-5)
    np.testing.assert_allclose(tape.stats_out["n"].mean, prev.mean)
    np.testing.assert_allclose(tape.stats_out["n"].var, prev.var)


def test_alignment_recursion_matches_sequential_update():
    x, _, prev = _norm_case()
    observed = fa.frame_statistics(x)
    beta = 0.5
    got = fa.align(prev, observed, beta)
    m, v = prev.mean, prev.var
    for t in range(x.shape[1]):
        m = (1 - beta) * m + beta * observed.mean[:, t]
        v = (1 - beta) * v + beta * observed.var[:, t]
        np.testing.assert_allclose(got.mean[:, t], m, rtol=1e-6)
        np.testing.assert_allclose(got.var[:, t], v, rtol=1e-6)


def test_source_statistics_are_an_ema_of_observed():
    src = {"n": fa.FeatureStats(jnp.zeros(()), jnp.ones(()))}
    obs = {"n": fa.FeatureStats(jnp.array(2.0), jnp.array(3.0))}
    new = fa.update_source(src, obs, 0.9)
    np.testing.assert_allclose(new["n"].mean, 0.2, rtol=1e-6)
    np.testing.assert_allclose(new["n"].var, 1.2, rtol=1e-6)


def test_conv_lstm_off_has_no_carry_and_fewer_params():
    cfg = dataclasses.replace(CFG, conv_lstm=False)
    _, params, _ = model.init(jax.random.PRNGKey(0), cfg)
    _, params_on, _ = model.init(jax.random.PRNGKey(0), CFG)
    assert model.init_carry(cfg, 1) == {}
    assert model.num_params(params) < model.num_params(params_on)


def test_bad_model_config_is_a_clear_error():
    with pytest.raises(ValueError, match="num_scales"):
        model.init(jax.random.PRNGKey(0), dataclasses.replace(CFG, num_scales=5))


def test_source_statistics_keep_layers_that_did_not_run():
    src = {"a": fa.FeatureStats(jnp.zeros(()), jnp.ones(())), "b": fa.FeatureStats(jnp.ones(()), jnp.ones(()))}
    new = fa.update_source(src, {"a": fa.FeatureStats(jnp.array(1.0), jnp.array(1.0))}, 0.5)
    np.testing.assert_allclose(new["a"].mean, 0.5)
    assert new["b"] is src["b"]
