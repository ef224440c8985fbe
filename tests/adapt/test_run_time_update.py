"""The run-time update rule (`jaxvo.meta.online.online_optimizer`) against hand-computed steps."""

import jax.numpy as jnp
import numpy as np
import optax
import pytest

from jaxvo import config
from jaxvo.meta.online import online_optimizer


def _rule(*assignments):
    return online_optimizer(config.override(config.tiny(), list(assignments)))


def _steps(opt, theta0, grads):
    """Applies `opt` to `theta0` with each gradient of `grads` in turn -> the parameters after each."""
    theta, state, out = theta0, opt.init(theta0), []
    for g in grads:
        updates, state = opt.update(g, state, theta)
        theta = optax.apply_updates(theta, updates)
        out.append(np.asarray(theta))
    return out


def test_anchor_pulls_toward_the_pretrained_weights_by_hand():
    lr, lam = 0.1, 0.5
    theta0 = jnp.array([1.0, -2.0, 0.5])
    g1 = jnp.array([2.0, 1.0, -4.0])
    zero = jnp.zeros(3)
    got = _steps(_rule(f"adapt.lr={lr}", f"adapt.anchor={lam}"), theta0, [g1, zero, zero])
    # Step 1 starts at theta_0: the pull is zero, a plain SGD step.
    t1 = np.asarray(theta0) - lr * np.asarray(g1)
    np.testing.assert_allclose(got[0], t1, rtol=1e-6)
    # Without a gradient the deviation from theta_0 shrinks by (1 - lr lam) per step.
    for k, t in enumerate(got[1:], start=1):
        np.testing.assert_allclose(t - np.asarray(theta0), (1 - lr * lam) ** k * (t1 - np.asarray(theta0)), rtol=1e-5)


def test_anchor_and_decay_add_before_adam():
    lr, lam, wd = 1e-2, 0.3, 0.01
    theta0 = jnp.array([1.0, -2.0])
    grads = [jnp.array([0.5, -1.0]), jnp.array([-0.2, 0.4])]
    got = _steps(_rule("adapt.optimizer=adam", f"adapt.lr={lr}", f"adapt.anchor={lam}", f"adapt.weight_decay={wd}"),
                 theta0, grads)
    # By hand: g <- g + wd theta + lam (theta - theta_0), then Adam (b1 0.9, b2 0.99 for `tiny`).
    cfg = config.tiny()
    b1, b2, eps = cfg.train.adam_b1, cfg.train.adam_b2, 1e-8
    theta, m, v, want = np.asarray(theta0), 0.0, 0.0, []
    for k, g in enumerate(grads, start=1):
        g = np.asarray(g) + wd * theta + lam * (theta - np.asarray(theta0))
        m, v = b1 * m + (1 - b1) * g, b2 * v + (1 - b2) * g * g
        theta = theta - lr * (m / (1 - b1 ** k)) / (np.sqrt(v / (1 - b2 ** k)) + eps)
        want.append(theta)
    np.testing.assert_allclose(np.stack(got), np.stack(want), rtol=1e-5)


@pytest.mark.parametrize("optimizer", ["sgd", "adam"])
def test_zero_anchor_is_the_plain_rule(optimizer):
    theta0 = jnp.array([0.3, 0.7])
    grads = [jnp.array([1.0, -1.0]), jnp.array([0.5, 2.0])]
    plain = _steps(_rule(f"adapt.optimizer={optimizer}", "adapt.lr=0.05"), theta0, grads)
    zero = _steps(_rule(f"adapt.optimizer={optimizer}", "adapt.lr=0.05", "adapt.anchor=0"), theta0, grads)
    np.testing.assert_array_equal(np.stack(plain), np.stack(zero))
