"""`loss.hold_depth_scale`: the view synthesis sees the network's depth, but its gradient cannot
move a depth map's overall scale (`jaxvo.meta.task._held_scale`), checked by directional
derivatives; and its run-time setting `adapt.hold_depth_scale` (`run_time_config`)."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxvo import config
from jaxvo.meta.online import run_time_config
from jaxvo.meta.task import _held_scale, task_loss


def test_held_scale_keeps_the_value_and_removes_the_scale_direction():
    """`d g'/g` equals `d`; its derivative along `d` itself (a common scale of one map) is zero,
    along a direction of zero mean log it is that direction, and each map is its own."""
    rng = np.random.default_rng(0)
    d = jnp.asarray(rng.uniform(1.0, 20.0, (2, 3, 4, 5, 1)), jnp.float32)
    np.testing.assert_allclose(_held_scale(d), d, rtol=1e-6)
    _, along_scale = jax.jvp(_held_scale, (d,), (d,))
    np.testing.assert_allclose(along_scale, 0.0, atol=1e-4)
    u = rng.normal(size=d.shape)
    u = u - u.mean(axis=(2, 3, 4), keepdims=True)  # zero mean of d log d / d: the shape only
    v = jnp.asarray(u, jnp.float32) * d
    _, along_shape = jax.jvp(_held_scale, (d,), (v,))
    np.testing.assert_allclose(along_shape, v, rtol=1e-4, atol=1e-4)
    one_map = jnp.zeros_like(d).at[0, 1].set(d[0, 1])  # scaling map (0, 1) leaves the others
    _, t = jax.jvp(_held_scale, (d,), (one_map,))
    np.testing.assert_allclose(t, 0.0, atol=1e-4)
    # any loss of the held depth: no derivative with respect to a common scale of the maps
    f = lambda c: jnp.sum(jnp.sin(_held_scale(c * d)))  # noqa: E731
    assert abs(float(jax.grad(f)(1.0))) < 1e-3
    assert abs(float(jax.grad(lambda c: jnp.sum(jnp.sin(c * d)))(1.0))) > 1.0


def test_the_loss_keeps_its_value_and_its_gradient_changes(micro_net, loss_task):
    """With `loss.hold_depth_scale` the window's loss is the plain one and its gradient differs
    (the component that scales the depth is gone); `adapt.hold_depth_scale` sets it at run time."""
    cfg, graphdef, params, state, window = micro_net
    held, plain = loss_task(cfg, graphdef, hold_depth_scale=True), loss_task(cfg, graphdef)
    (l1, _), g1 = jax.value_and_grad(lambda th: task_loss(th, state, window, held), has_aux=True)(params)
    (l0, _), g0 = jax.value_and_grad(lambda th: task_loss(th, state, window, plain), has_aux=True)(params)
    np.testing.assert_allclose(l1, l0, rtol=1e-6)
    diff = max(float(jnp.abs(a - b).max()) for a, b in zip(jax.tree.leaves(g1), jax.tree.leaves(g0)))
    assert diff > 1e-7
    assert not run_time_config(cfg).loss.hold_depth_scale
    assert run_time_config(config.override(cfg, ["adapt.hold_depth_scale=True"])).loss.hold_depth_scale
