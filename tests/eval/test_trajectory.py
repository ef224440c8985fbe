"""Chaining relative poses and aligning trajectories (Umeyama and the scale modes)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxvo.eval import trajectory as tr
from jaxvo.eval.tum import ate_rmse
from jaxvo.poses import se3

from .helpers import perturb, random_rigid, random_rotation, synthetic_drive


def _yaw(theta: float, t=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Rotation about the camera y axis by theta, then translation t."""
    T = np.eye(4)
    c, s = np.cos(theta), np.sin(theta)
    T[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    T[:3, 3] = t
    return T


def test_chain_relative_follows_T_w_t_equals_T_w_prev_at_T_prev_cur():
    # Every step: move 1 m forward (camera z) and turn 90 deg: a 1 m square, back at start.
    step = _yaw(np.pi / 2, (0.0, 0.0, 1.0))
    traj = se3.chain_relative(np.stack([step] * 4))
    np.testing.assert_allclose(traj[0], np.eye(4))
    np.testing.assert_allclose(traj[1, :3, 3], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(traj[2, :3, 3], [1, 0, 1], atol=1e-12)  # turned +90 about y
    np.testing.assert_allclose(traj[4], np.eye(4), atol=1e-12)


def test_chain_relative_and_relative_poses_are_inverses():
    traj = synthetic_drive(50, seed=2)
    start = random_rigid(np.random.default_rng(0))
    moved = start @ traj
    rel = se3.relative_poses(moved)
    assert rel.shape == (49, 4, 4)
    np.testing.assert_allclose(se3.chain_relative(rel, moved[0]), moved, atol=1e-9)


def test_nearest_rigid_is_the_polar_factor_and_leaves_rotations_alone():
    """`nearest_rigid` against SciPy's polar decomposition (the orthonormal factor is the nearest
    orthonormal matrix in the Frobenius norm); an exact rotation and every translation pass."""
    from scipy.linalg import polar

    rng = np.random.default_rng(4)
    T = np.stack([random_rigid(rng) for _ in range(6)])
    np.testing.assert_allclose(se3.nearest_rigid(T), T, atol=1e-14)
    bent = T.copy()
    bent[:, :3, :3] += 1e-3 * rng.normal(size=(6, 3, 3))
    fixed = se3.nearest_rigid(bent)
    for f, b in zip(fixed, bent):
        np.testing.assert_allclose(f[:3, :3], polar(b[:3, :3])[0], atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(f[:3, :3]), 1.0, atol=1e-12)
    np.testing.assert_array_equal(fixed[:, :3, 3], bent[:, :3, 3])
    np.testing.assert_array_equal(fixed[:, 3], bent[:, 3])


def test_chain_of_float32_rotations_stays_on_se3():
    """600 float32 relative poses, each a rotation scaled by 1 + 3e-6 (what a refinement's
    composed float32 increments give): the plain product's determinant drifts by 0.2 %, the
    chain's stays 1, and its rotations are those of the exact chain."""
    rng = np.random.default_rng(5)
    exact = np.stack([_yaw(float(a), (0.0, 0.0, 1.0)) for a in rng.normal(0.0, 0.01, 600)])
    noisy = exact.copy()
    noisy[:, :3, :3] *= 1.0 + 3e-6
    noisy = noisy.astype(np.float32)
    plain = np.linalg.multi_dot(list(noisy.astype(np.float64)))
    assert abs(np.linalg.det(plain[:3, :3]) - 1.0) > 1e-3
    traj = se3.chain_relative(noisy)
    np.testing.assert_allclose(np.linalg.det(traj[:, :3, :3]), 1.0, atol=1e-12)
    np.testing.assert_allclose(traj[:, :3, :3], se3.chain_relative(exact)[:, :3, :3], atol=1e-5)


def test_inverse_of_rigid_transform():
    rng = np.random.default_rng(3)
    T = np.stack([random_rigid(rng) for _ in range(5)])
    np.testing.assert_allclose(se3.inverse(T) @ T, np.tile(np.eye(4), (5, 1, 1)), atol=1e-12)
    np.testing.assert_allclose(se3.inverse(T), np.linalg.inv(T), atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), scale=st.floats(0.01, 100.0),
       n=st.integers(3, 60))
def test_umeyama_recovers_known_similarity(seed, scale, n):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 3)) * rng.uniform(0.5, 10.0, size=3)
    R = random_rotation(rng)
    t = rng.normal(scale=20.0, size=3)
    y = scale * x @ R.T + t
    sim = tr.umeyama(x, y)
    assert sim.scale == pytest.approx(scale, rel=1e-8)
    np.testing.assert_allclose(sim.rotation, R, atol=1e-8)
    np.testing.assert_allclose(sim.translation, t, atol=1e-6 * (1 + abs(t).max()))
    assert np.linalg.det(sim.rotation) == pytest.approx(1.0)


def test_umeyama_without_scale_recovers_rigid_transform_and_never_reflects():
    rng = np.random.default_rng(5)
    x = rng.normal(size=(30, 3))
    R, t = random_rotation(rng), rng.normal(size=3)
    sim = tr.umeyama(x, x @ R.T + t, with_scale=False)
    assert sim.scale == 1.0
    np.testing.assert_allclose(sim.rotation, R, atol=1e-10)
    # A mirrored target: the best proper rotation, not a reflection.
    mirrored = x * [1, 1, -1]
    assert np.linalg.det(tr.umeyama(x, mirrored).rotation) == pytest.approx(1.0)


def test_umeyama_rejects_too_few_points():
    with pytest.raises(ValueError, match="at least 3"):
        tr.umeyama(np.zeros((2, 3)), np.zeros((2, 3)))


def test_apply_similarity_scales_translation_then_applies_R_t():
    rng = np.random.default_rng(1)
    poses = synthetic_drive(10)
    R, t, c = random_rotation(rng), rng.normal(size=3), 2.5
    out = tr.apply_similarity(poses, tr.Similarity(c, R, t))
    np.testing.assert_allclose(out[:, :3, 3], c * poses[:, :3, 3] @ R.T + t)
    np.testing.assert_allclose(out[:, :3, :3], R @ poses[:, :3, :3])


@pytest.mark.parametrize("mode", ["7dof", "6dof", "scale", "scale_7dof"])
def test_alignment_undoes_the_transform_it_models(mode):
    rng = np.random.default_rng(11)
    gt = synthetic_drive(80, seed=1)
    R = random_rotation(rng)
    c = 1.0 if mode == "6dof" else 0.37
    if mode.startswith("scale"):
        # Scale modes model a scale about the first pose, with the first poses equal.
        est = gt.copy()
        est[:, :3, 3] = c * (gt[:, :3, 3] - gt[0, :3, 3]) + gt[0, :3, 3]
    else:
        est = tr.apply_similarity(gt, tr.Similarity(c, R, rng.normal(size=3)))
    aligned, sim = tr.align(est, gt, mode)
    assert sim.scale == pytest.approx(1.0 / c, rel=1e-9)
    assert ate_rmse(gt[:, :3, 3], aligned[:, :3, 3]) < 1e-9
    np.testing.assert_allclose(aligned[:, :3, :3], gt[:, :3, :3], atol=1e-9)


def test_scale_mode_is_least_squares_over_positions_relative_to_first_frame():
    gt = synthetic_drive(60, seed=4)
    est = perturb(gt, seed=3, sigma_t=0.2)
    est = random_rigid(np.random.default_rng(2)) @ est  # a different world frame
    sim = tr.fit_alignment(est, gt, "scale")
    p = (se3.inverse(est[0]) @ est)[:, :3, 3]
    g = (se3.inverse(gt[0]) @ gt)[:, :3, 3]
    assert sim.scale == pytest.approx(np.sum(g * p) / np.sum(p * p), rel=1e-12)
    aligned = tr.apply_similarity(est, sim)
    np.testing.assert_allclose(aligned[0], gt[0], atol=1e-9)  # placed on the first GT pose
    # The least-squares scale minimises the anchored error: nudging it only makes it worse.
    def err(s):
        return np.sum((s * p - g) ** 2)
    assert err(sim.scale) < err(sim.scale * 1.01) and err(sim.scale) < err(sim.scale * 0.99)


def test_none_is_identity_and_unknown_mode_raises():
    gt = synthetic_drive(10)
    est = perturb(gt)
    aligned, sim = tr.align(est, gt, "none")
    np.testing.assert_array_equal(aligned, est)
    assert sim.scale == 1.0
    with pytest.raises(ValueError, match="unknown alignment mode"):
        tr.align(est, gt, "sim3")


def test_scale_of_a_static_estimate_raises_clearly():
    gt = synthetic_drive(10)
    with pytest.raises(ValueError, match="does not move"):
        tr.fit_alignment(np.tile(np.eye(4), (10, 1, 1)), gt, "scale")
