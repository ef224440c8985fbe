"""`model.input_downsample`: the networks on the area-averaged window, the loss at full size.

Oracles: OpenCV's INTER_AREA and INTER_LINEAR resizes, and the same parameters run by a
network of the small size (`input_downsample = 1` at `H / f x W / f`), which must give the same
poses and the same disparities before their upsampling.
"""

import dataclasses
import functools

import cv2
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxvo import config
from jaxvo.meta import task as task_mod
from jaxvo.nets import model
from jaxvo.nets import statistics as st

F = 2
SMALL = config.micro().model  # 16x32, the network's own size
BIG = dataclasses.replace(SMALL, height=SMALL.height * F, width=SMALL.width * F, input_downsample=F)
B = 1


@pytest.fixture(scope="module")
def nets():
    graphdef_s, params, stats = model.init(jax.random.PRNGKey(0), SMALL)
    graphdef_b, params_b, _ = model.init(jax.random.PRNGKey(0), BIG)
    assert jax.tree.map(jnp.shape, params) == jax.tree.map(jnp.shape, params_b)  # the same weights fit both
    frames = jax.random.uniform(jax.random.PRNGKey(1), (B, BIG.window_len, BIG.height, BIG.width, 3))
    run = lambda g, cfg, x: jax.jit(functools.partial(model.apply, g, beta=0.5, downsample=cfg.input_downsample))(  # noqa: E731
        params, st.stream_stats(stats, B), x, model.init_carry(cfg, B))
    return graphdef_s, graphdef_b, params, stats, frames, run


def _cv_area(frames: np.ndarray, f: int) -> np.ndarray:
    b, n, h, w, c = frames.shape
    flat = frames.reshape(b * n, h, w, c)
    out = [cv2.resize(x, (w // f, h // f), interpolation=cv2.INTER_AREA) for x in flat]
    return np.stack(out).reshape(b, n, h // f, w // f, c)


def test_networks_see_the_area_average_and_the_outputs_come_back_at_full_size(nets):
    graphdef_s, graphdef_b, params, stats, frames, run = nets
    frames_np = np.asarray(frames, np.float32)
    small = _cv_area(frames_np, F)
    out_s, stats_s, carry_s = run(graphdef_s, SMALL, jnp.asarray(small))
    out_b, stats_b, carry_b = run(graphdef_b, BIG, frames)
    np.testing.assert_allclose(out_b["pose"], out_s["pose"], rtol=1e-4, atol=1e-6)
    jax.tree.map(lambda a, b: np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6), (stats_b, carry_b),
                 (stats_s, carry_s))
    for s, (d_b, disp_b, disp_s) in enumerate(zip(out_b["depth"], out_b["disp"], out_s["disp"])):
        h, w = disp_s.shape[2:4]
        assert disp_b.shape == (B, BIG.window_len, h * F, w * F, 1)
        # OpenCV's bilinear upsampling (half-pixel centres, clamped edges) of the small network's disparity
        ref = np.stack([cv2.resize(np.asarray(x[..., 0]), (w * F, h * F), interpolation=cv2.INTER_LINEAR)
                        for x in np.asarray(disp_s).reshape(-1, h, w, 1)]).reshape(disp_b.shape)
        np.testing.assert_allclose(disp_b, ref, rtol=1e-4, atol=1e-6)
        np.testing.assert_allclose(d_b * disp_b, 1.0, rtol=1e-5)
    assert out_b["depth"][0].shape[2:4] == (BIG.height, BIG.width)


def test_the_loss_runs_at_full_size_and_its_gradient_is_finite(nets):
    _, graphdef_b, params, stats, frames, _ = nets
    cfg = dataclasses.replace(config.micro(), model=BIG)
    task = task_mod.Task.bind(graphdef_b, cfg, beta=1.0, carry_index=0)
    K = jnp.array([[[0.6 * BIG.width, 0, BIG.width / 2 - 0.5], [0, 0.6 * BIG.width, BIG.height / 2 - 0.5], [0, 0, 1]]])
    state = task_mod.initial_state(stats, cfg, B)
    (loss, aux), grads = jax.jit(jax.value_and_grad(task_mod.task_loss, has_aux=True), static_argnums=3)(
        params, state, {"images": frames, "K": K}, task)
    assert aux["depth"].shape == (B, BIG.window_len, BIG.height, BIG.width, 1)
    assert np.isfinite(float(loss))
    leaves = jax.tree.leaves(grads)
    assert all(bool(jnp.all(jnp.isfinite(g))) for g in leaves) and any(float(jnp.abs(g).max()) > 0 for g in leaves)


@pytest.mark.parametrize("field, value, expected", [
    ("input_downsample", 0, "an integer >= 1"),
    ("input_downsample", 3, "a factor of model.height=32 and model.width=64"),
    ("input_downsample", 32, "at least 2x2 px"),
])
def test_bad_factors_are_named(field, value, expected):
    cfg = dataclasses.replace(config.micro(), model=dataclasses.replace(BIG, **{field: value}))
    with pytest.raises(ValueError, match=f"model.{field}={value}.*{expected}"):
        config.validate(cfg)
