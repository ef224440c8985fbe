"""`loss.lambda_p` (jaxvo/losses/pose_prior.py) against a hand-computed case, and
`loss.prior_warp`'s view synthesis: a known prior takes the pose's place in the warp."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxvo.geometry import pose_vec_to_matrix
from jaxvo.losses.pose_prior import pose_prior_loss
from jaxvo.meta.task import task_loss


def test_pose_prior_loss_by_hand():
    prior_vec = np.array([[0.01, 0.0, 0.0, 0.0, 0.0, 2.0],  # 0.01 rad about x, 2 units forward
                          [0.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    pose = prior_vec.copy()
    pose[0, 0] += 0.005  # 0.5 rotation units: quadratic, 0.125
    pose[0, 5] += 0.06  # 3 % of 2: linear, 2.5
    pose[1, 1] += 0.5  # the second pair: its prior unknown
    prior = pose_vec_to_matrix(jnp.asarray(prior_vec, jnp.float32))
    got = pose_prior_loss(jnp.asarray(pose, jnp.float32), prior, jnp.array([1.0, 0.0]))
    np.testing.assert_allclose(got, (0.125 + 2.5) / 6, rtol=1e-4)
    np.testing.assert_allclose(pose_prior_loss(jnp.asarray(pose, jnp.float32), prior, jnp.zeros(2)), 0.0)
    # the gradient reaches the pose and not the prior
    g_pose, g_prior = jax.grad(pose_prior_loss, argnums=(0, 1))(jnp.asarray(pose, jnp.float32), prior,
                                                                 jnp.array([1.0, 0.0]))
    np.testing.assert_allclose(g_pose[0, 0], 0.5 / 0.01 / 6, rtol=1e-3)
    np.testing.assert_allclose(g_pose[0, 5], 1.0 / (0.01 * 2.0) / 6, rtol=1e-3)
    assert np.all(np.asarray(g_pose[1]) == 0) and np.all(np.asarray(g_prior) == 0)


@pytest.fixture(scope="module")
def net(micro_net):
    return micro_net


def test_prior_warp_takes_the_pose_out_of_the_view_synthesis(net, loss_task):
    """With every pair's prior known and equal to the network's own pose, the loss is the plain
    one, but PoseNet gets no gradient from it (the warp's pose is a constant); unknown pairs
    warp with the network's pose as before. Without the window's prior the loss refuses."""
    cfg, graphdef, params, state, window = net
    p = cfg.model.window_len - 1
    plain = loss_task(cfg, graphdef)
    loss, aux = task_loss(params, state, window, plain)
    prior = {"pose_prior": pose_vec_to_matrix(aux["pose"]), "prior_known": jnp.ones((1, p))}
    warp = loss_task(cfg, graphdef, prior_warp=True)
    got, _ = task_loss(params, state, {**window, **prior}, warp)
    np.testing.assert_allclose(got, loss, rtol=1e-5)
    grad = lambda task, w: jax.grad(lambda th: task_loss(th, state, w, task)[0])(params)
    pose_grads = lambda g: [np.asarray(x) for path, x in jax.tree_util.tree_leaves_with_path(g)
                            if jax.tree_util.keystr(path).startswith("['pose'")]
    g_known = pose_grads(grad(warp, {**window, **prior}))
    g_plain = pose_grads(grad(plain, window))
    assert g_known and all(np.all(x == 0) for x in g_known)
    assert any(np.abs(x).max() > 0 for x in g_plain)
    unknown = {**prior, "prior_known": jnp.zeros((1, p))}
    g_unknown = pose_grads(grad(warp, {**window, **unknown}))
    for a, b in zip(g_unknown, g_plain):
        np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-8)
    with pytest.raises(ValueError, match="pose_prior"):
        task_loss(params, state, window, warp)
    # lambda_p adds lambda_p times the pull toward the prior: 0 at the network's own pose
    pull = loss_task(cfg, graphdef, lambda_p=2.0)
    moved = {**prior, "pose_prior": pose_vec_to_matrix(aux["pose"] + 0.01)}
    got0, _ = task_loss(params, state, {**window, **prior}, pull)
    got1, aux1 = task_loss(params, state, {**window, **moved}, pull)
    np.testing.assert_allclose(got0, loss, rtol=1e-5)
    np.testing.assert_allclose(got1, loss + 2.0 * aux1["terms"]["pose_prior"], rtol=1e-5)
    assert float(aux1["terms"]["pose_prior"]) > 0
