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
from jaxvo.nets import statistics as st
from jaxvo.nets.conv_lstm import ConvLSTM, zeros_state

CFG = config.tiny().model
B = 2


@pytest.fixture(scope="module")
def net():
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), CFG)
    frames = jax.random.uniform(jax.random.PRNGKey(1), (B, CFG.window_len, CFG.height, CFG.width, 3))
    run = jax.jit(functools.partial(model.apply, graphdef, carry_index=0))
    return graphdef, params, stats, frames, run


def test_output_shapes_and_ranges(net):
    _, params, stats, frames, run = net
    out, new_stats, carry = run(params, st.stream_stats(stats, B), frames, model.init_carry(CFG, B), beta=0.5)
    n, h, w = CFG.window_len, CFG.height, CFG.width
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
    s0, c0 = st.stream_stats(stats, B), model.init_carry(CFG, B)
    a = run(params, s0, frames, c0, beta=0.5)
    b = run(params, s0, frames, c0, beta=0.5)
    chex_equal = jax.tree.map(lambda x, y: np.array_equal(np.asarray(x), np.asarray(y)), a, b)
    assert all(jax.tree.leaves(chex_equal))
    assert all(jax.tree.leaves(jax.tree.map(lambda x, y: np.array_equal(x, np.asarray(y)), before, params)))


def test_carry_and_stats_change_the_prediction(net):
    _, params, stats, frames, run = net
    s0, c0 = st.stream_stats(stats, B), model.init_carry(CFG, B)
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
    prev = st.FeatureStats(jnp.array([0.5, -1.0]), jnp.array([2.0, 0.3]))
    return x, norm, prev


def test_feature_alignment_beta_one_is_plain_layer_norm_per_frame():
    x, norm, prev = _norm_case()
    ctx = st.Alignment({"n": prev}, 1.0, 1, "frame")
    y, out = norm(x, ctx)
    mu = x.mean(axis=(2, 3, 4), keepdims=True)
    var = x.var(axis=(2, 3, 4), keepdims=True)
    expected = (x - mu) / jnp.sqrt(var + 1e-5) * norm.scale[...] + norm.bias[...]
    np.testing.assert_allclose(y, expected, atol=1e-5)
    np.testing.assert_allclose(out["n"].carried.mean, mu[:, 1, 0, 0, 0], atol=1e-5)


@pytest.mark.parametrize("unit", ["frame", "window"])
def test_feature_alignment_beta_zero_keeps_source_statistics(unit):
    x, norm, prev = _norm_case()
    ctx = st.Alignment({"n": prev}, 0.0, 2, unit)
    y, out = norm(x, ctx)
    expand = (slice(None), None, None, None, None)
    expected = (x - prev.mean[expand]) / jnp.sqrt(prev.var[expand] + 1e-5) * norm.scale[...] + norm.bias[...]
    np.testing.assert_allclose(y, expected, atol=1e-5)
    np.testing.assert_allclose(out["n"].carried.mean, prev.mean)
    np.testing.assert_allclose(out["n"].carried.var, prev.var)


def test_feature_alignment_beta_one_is_layer_norm_over_the_window():
    x, norm, prev = _norm_case()
    ctx = st.Alignment({"n": prev}, 1.0, 1, "window")
    y, out = norm(x, ctx)
    mu = x.mean(axis=(1, 2, 3, 4), keepdims=True)  # one F_hat_i per window D_i
    var = x.var(axis=(1, 2, 3, 4), keepdims=True)
    expected = (x - mu) / jnp.sqrt(var + 1e-5) * norm.scale[...] + norm.bias[...]
    np.testing.assert_allclose(y, expected, atol=1e-5)
    np.testing.assert_allclose(out["n"].carried.mean, mu[:, 0, 0, 0, 0], atol=1e-5)


def test_per_window_alignment_over_two_windows_by_hand():
    """Eqs. 5-7 per iteration: F_0 = F_s, F_i = (1 - beta) F_{i-1} + beta F_hat_i, with F_hat_i
    pooled over D_i; computed by hand in NumPy over two consecutive windows."""
    x, norm, prev = _norm_case()
    x2 = 1.0 - 0.5 * x[:, ::-1]  # a second window with other statistics
    beta, eps = 0.5, 1e-5
    f_s = st.FeatureStats(np.array([0.5, -1.0]), np.array([2.0, 0.3]))
    state = prev
    m, v = f_s.mean, f_s.var
    for win in (x, x2):
        ctx = st.Alignment({"n": state}, beta, 0, "window")
        y, out = norm(win, ctx)
        xn = np.asarray(win, np.float64)
        m_hat = xn.reshape(2, -1).mean(1)
        v_hat = ((xn.reshape(2, -1) - m_hat[:, None]) ** 2).mean(1)
        m, v = (1 - beta) * m + beta * m_hat, (1 - beta) * v + beta * v_hat
        e = (slice(None), None, None, None, None)
        expected = (xn - m[e]) / np.sqrt(v[e] + eps) * np.asarray(norm.scale[...]) + np.asarray(norm.bias[...])
        np.testing.assert_allclose(y, expected, rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(out["n"].carried.mean, m, rtol=1e-5)
        np.testing.assert_allclose(out["n"].carried.var, v, rtol=1e-5)
        state = out["n"].carried


def _numpy_conv_same(x, k, b):
    """'SAME' 2-D convolution (cross-correlation), NHWC x HWIO, stride 1, in NumPy."""
    kh, kw = k.shape[:2]
    xp = np.pad(x, ((0, 0), (kh // 2, kh // 2), (kw // 2, kw // 2), (0, 0)))
    out = np.zeros(x.shape[:3] + (k.shape[3],))
    for i in range(kh):
        for j in range(kw):
            out += np.einsum("bhwc,co->bhwo", xp[:, i:i + x.shape[1], j:j + x.shape[2]], k[i, j])
    return out + b


def test_conv_lstm_matches_numpy_gate_equations_from_a_random_state():
    """The cell against a NumPy transcription of the ConvLSTM equations (Shi et al. 2015, with
    the +1 forget bias), from a random non-zero (h, c): an ignored input state, swapped gates
    or a dropped cell state fail here."""
    sig = lambda z: 1 / (1 + np.exp(-z))
    cell = ConvLSTM(3, 3, rngs=nnx.Rngs(4))
    x = np.asarray(jax.random.normal(jax.random.PRNGKey(5), (2, 4, 5, 6, 3)), np.float64)
    h0 = np.asarray(jax.random.normal(jax.random.PRNGKey(6), (2, 5, 6, 3)), np.float64)
    c0 = np.asarray(jax.random.normal(jax.random.PRNGKey(7), (2, 5, 6, 3)), np.float64)
    k, b = np.asarray(cell.gates.kernel[...], np.float64), np.asarray(cell.gates.bias[...], np.float64)
    hs, carried = cell(jnp.asarray(x, jnp.float32), zeros_state(2, 5, 6, 3)._replace(
        h=jnp.asarray(h0, jnp.float32), c=jnp.asarray(c0, jnp.float32)), carry_index=1)
    h, c, ref = h0, c0, []
    for t in range(4):
        z = _numpy_conv_same(np.concatenate([x[:, t], h], -1), k, b)
        i, f, o, g = np.split(z, 4, axis=-1)
        c = sig(f + 1.0) * c + sig(i) * np.tanh(g)
        h = sig(o) * np.tanh(c)
        ref.append(h)
        if t == 1:
            ref_carry = (h, c)
    np.testing.assert_allclose(hs, np.stack(ref, 1), atol=1e-5)
    np.testing.assert_allclose(carried.h, ref_carry[0], atol=1e-5)
    np.testing.assert_allclose(carried.c, ref_carry[1], atol=1e-5)


def test_alignment_recursion_matches_sequential_update():
    x, _, prev = _norm_case()
    observed = st.frame_statistics(x)
    beta = 0.5
    got = st.align(prev, observed, beta)
    m, v = prev.mean, prev.var
    for t in range(x.shape[1]):
        m = (1 - beta) * m + beta * observed.mean[:, t]
        v = (1 - beta) * v + beta * observed.var[:, t]
        np.testing.assert_allclose(got.mean[:, t], m, rtol=1e-6)
        np.testing.assert_allclose(got.var[:, t], v, rtol=1e-6)


def test_source_statistics_are_an_ema_of_observed():
    src = {"n": st.FeatureStats(jnp.zeros(()), jnp.ones(()))}
    obs = {"n": st.FeatureStats(jnp.array(2.0), jnp.array(3.0))}
    new = st.update_source(src, obs, 0.9)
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
    src = {"a": st.FeatureStats(jnp.zeros(()), jnp.ones(())), "b": st.FeatureStats(jnp.ones(()), jnp.ones(()))}
    new = st.update_source(src, {"a": st.FeatureStats(jnp.array(1.0), jnp.array(1.0))}, 0.5)
    np.testing.assert_allclose(new["a"].mean, 0.5)
    assert new["b"] is src["b"]


def test_encoder_shapes_are_what_the_network_computes(net):
    """`Encoder.feature_shapes` (what `init_carry` and the decoders read) against the features
    the built encoder produces, and the ConvLSTM carry the network hands on."""
    from jaxvo.nets.encoders import encoder_class

    graphdef, params, stats, frames, run = net
    enc = encoder_class(CFG.encoder)
    net_ = nnx.merge(graphdef, params)
    ctx = st.Alignment(st.stream_stats(stats, B), 1.0, 0, "window")
    skips, _, _ = net_.depth.encoder(frames, ctx, model.init_carry(CFG, B)["depth"])
    assert [s.shape[2:] for s in skips] == enc.feature_shapes(CFG.depth_channels, CFG.height, CFG.width)
    _, _, carry = run(params, st.stream_stats(stats, B), frames, model.init_carry(CFG, B), beta=0.5)
    for name, channels in (("depth", CFG.depth_channels), ("pose", CFG.pose_channels)):
        assert carry[name].h.shape == (B, *enc.feature_shapes(channels, CFG.height, CFG.width)[-1])


def test_pixel_coords_are_column_and_row_in_minus_one_one():
    from jaxvo.nets.pose_net import pixel_coords

    c = np.asarray(pixel_coords(3, 5))
    assert c.shape == (3, 5, 2)
    np.testing.assert_allclose(c[0, :, 0], [-1.0, -0.5, 0.0, 0.5, 1.0])  # column, along W
    np.testing.assert_allclose(c[:, 0, 1], [-1.0, 0.0, 1.0])  # row, along H
    np.testing.assert_allclose(c[:, 2, 0], 0.0)
    np.testing.assert_allclose(c[1, :, 1], 0.0)


def test_pose_coords_feed_two_more_channels_that_the_pose_depends_on(net):
    """`model.pose_coords`: the PoseNet's first kernel reads 10 channels, and the pose moves
    when only the kernel slice of the two coordinate channels changes."""
    _, params_off, _, frames, _ = net
    cfg = dataclasses.replace(CFG, pose_coords=True)
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), cfg)
    k_off = params_off["pose"]["encoder"]["layers"]["0a"]["conv"]["kernel"]
    k = params["pose"]["encoder"]["layers"]["0a"]["conv"]["kernel"]
    assert k_off.shape[2] == 8 and k.shape[2] == 10
    run = functools.partial(model.apply, graphdef, carry_index=0)
    args = (st.stream_stats(stats, B), frames, model.init_carry(cfg, B))
    pose = run(params, *args, beta=0.5)[0]["pose"]
    moved = jax.tree.map(lambda x: x, params)
    moved["pose"]["encoder"]["layers"]["0a"]["conv"]["kernel"] = k.at[:, :, 8:].add(0.5)
    assert pose.shape == (B, CFG.window_len - 1, 6)
    assert not np.allclose(run(moved, *args, beta=0.5)[0]["pose"], pose, atol=1e-5)
