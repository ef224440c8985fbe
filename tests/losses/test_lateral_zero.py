"""`loss.lateral_zero`, the vehicle's motion model in the view synthesis, against an independent
path (`loss.prior_warp` with the network's pose without its sideways step as the prior), and its
run-time setting `adapt.loss_lateral_zero` (`run_time_config`, `for_sequence`)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxvo import config
from jaxvo.geometry import pose_vec_to_matrix
from jaxvo.meta.online import for_sequence, make_step, run_time_config
from jaxvo.meta.task import task_loss


def _lateral_grad(task, params, state, window):
    """The loss's gradient with respect to the translation head's lateral output (its bias and
    kernel column 0: camera x), and with respect to the others."""
    g = jax.grad(lambda th: task_loss(th, state, window, task)[0])(params)["pose"]["translation"]["out"]
    g = {k: np.asarray(v) for k, v in g.items()}
    return (np.abs(g["bias"][0]) + np.abs(g["kernel"][:, 0]).sum(),
            np.abs(g["bias"][1:]).sum() + np.abs(g["kernel"][:, 1:]).sum())


def test_lateral_zero_warps_with_the_pose_without_its_sideways_step(micro_net, loss_task):
    """The loss equals the one whose every pair warps with the network's pose with camera x set to
    zero (a constant prior); the lateral output gets no gradient, the other translations do, and
    the plain loss differs once the network steps sideways."""
    cfg, graphdef, params, state, window = micro_net
    p = cfg.model.window_len - 1
    # a network that steps sideways: the lateral output's bias moved
    params = jax.tree_util.tree_map(lambda x: x, params)
    params["pose"]["translation"]["out"]["bias"] = params["pose"]["translation"]["out"]["bias"].at[0].add(0.5)
    zero = loss_task(cfg, graphdef, lateral_zero=True)
    got, aux = task_loss(params, state, window, zero)
    T = pose_vec_to_matrix(aux["pose"]).at[..., 0, 3].set(0.0)
    assert float(np.abs(np.asarray(aux["pose"])[..., 3]).min()) > 1e-3  # the network's own x is not zero
    prior = {"pose_prior": T, "prior_known": jnp.ones((1, p))}
    want, _ = task_loss(params, state, {**window, **prior}, loss_task(cfg, graphdef, prior_warp=True))
    np.testing.assert_allclose(got, want, rtol=1e-6)
    plain, _ = task_loss(params, state, window, loss_task(cfg, graphdef))
    assert abs(float(plain) - float(got)) > 1e-6
    # with `loss.prior_warp`, the pairs whose prior is unknown still warp without the sideways step
    unknown = {"pose_prior": T, "prior_known": jnp.zeros((1, p))}
    both, _ = task_loss(params, state, {**window, **unknown}, loss_task(cfg, graphdef, lateral_zero=True, prior_warp=True))
    np.testing.assert_allclose(both, got, rtol=1e-6)
    lateral, others = _lateral_grad(zero, params, state, window)
    assert lateral == 0.0 and others > 0
    assert _lateral_grad(loss_task(cfg, graphdef), params, state, window)[0] > 0


def test_the_run_time_setting_is_resolved_per_sequence(micro_net):
    """`adapt.loss_lateral_zero`: "on" sets `loss.lateral_zero` at run time; "kitti" is "on" for
    KITTI-layout sequences and "off" with `loss.lateral_zero` False for the others (a handheld
    camera moves sideways); a step cannot be built before it is resolved."""
    cfg, graphdef, *_ = micro_net
    assert not run_time_config(cfg).loss.lateral_zero
    assert run_time_config(config.override(cfg, ["adapt.loss_lateral_zero=on"])).loss.lateral_zero
    kitti = config.override(cfg, ["adapt.loss_lateral_zero=kitti", "loss.lateral_zero=True"])
    car = for_sequence(kitti, "kitti")
    assert car.adapt.loss_lateral_zero == "on" and run_time_config(car).loss.lateral_zero
    for kind in ("tum", "folder", "video"):
        hand = for_sequence(kitti, kind)
        assert hand.adapt.loss_lateral_zero == "off" and not run_time_config(hand).loss.lateral_zero
    with pytest.raises(ValueError, match="loss_lateral_zero='kitti' depends on the sequence"):
        make_step(graphdef, kitti, online="naive")
    with pytest.raises(ValueError, match="adapt.loss_lateral_zero='sideways': expected one of 'off', 'on', 'kitti'"):
        config.validate(config.override(cfg, ["adapt.loss_lateral_zero=sideways"]))
