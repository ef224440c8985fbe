"""Direct photometric pose refinement (jaxvo/geometry/refine.py): the solver against NumPy; on an
exactly consistent pair (two analytic textured planes seen by two cameras) a perturbed pose goes
back to the truth, the truth stays, a turn of a few pixels needs the coarse levels, a brightness
change is seen through, the lateral translation is held; on a rendered pair it gets closer to
the truth; an untextured pair stays put."""

from __future__ import annotations

import functools

import cv2
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxvo.data import load_window, open_sequence, synth
from jaxvo.geometry.refine import refine_pose, solve_spd

SIZE = (64, 192)


def test_solve_spd_matches_numpy():
    rng = np.random.default_rng(0)
    for n in (1, 3, 8):
        A = rng.normal(size=(n, n))
        A = A @ A.T + n * np.eye(n)
        b = rng.normal(size=n)
        np.testing.assert_allclose(solve_spd(jnp.asarray(A, jnp.float32), jnp.asarray(b, jnp.float32)),
                                   np.linalg.solve(A, b), rtol=1e-4, atol=1e-5)


def _texture(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A smooth RGB texture of two surface coordinates (m): sinusoids of 0.6-3 m wavelength."""
    ch = [np.sin(2.1 * a + 0.3) * np.cos(1.7 * b) + 0.5 * np.sin(5.3 * a - 3.1 * b),
          np.sin(3.7 * b + 1.0) + 0.4 * np.cos(4.4 * a + 2.2 * b),
          np.cos(2.9 * a - 1.3) * np.sin(2.3 * b + 0.5) + 0.3 * np.sin(7.9 * b)]
    return (0.5 + 0.2 * np.stack(ch, -1)).astype(np.float32)


def _view(T_ref_cam: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The image and z-depth seen by a camera at `T_ref_cam` of a world of two textured planes
    in the reference camera's frame: the ground `y = 1.5` (y down) and a wall `z = 25`."""
    h, w = SIZE
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    rays = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(K).T  # camera frame, z = 1
    d = rays @ T_ref_cam[:3, :3].T
    o = T_ref_cam[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam_ground = np.where(d[..., 1] > 1e-6, (1.5 - o[1]) / d[..., 1], np.inf)
        lam_wall = np.where(d[..., 2] > 1e-6, (25.0 - o[2]) / d[..., 2], np.inf)
    lam = np.minimum(lam_ground, lam_wall)
    X = o + lam[..., None] * d
    image = np.where((lam_ground < lam_wall)[..., None], _texture(X[..., 0], X[..., 2]), _texture(X[..., 0], X[..., 1]))
    return image, (lam * rays[..., 2])[..., None].astype(np.float32)


@pytest.fixture(scope="module")
def analytic():
    """A pair with exact geometry: target at the origin, source 0.8 m behind, pitched, yawed
    and rolled: target, source, the target's depth, the true T_src_tgt, K."""
    K = np.array([[111.2, 0, 95.5], [0, 122.4, 31.1], [0, 0, 1]], np.float64)
    T_tgt_src = np.eye(4)
    T_tgt_src[:3, :3] = cv2.Rodrigues(np.radians([0.3, -0.6, 0.2]))[0]
    T_tgt_src[:3, 3] = [0.0, 0.01, -0.8]
    target, depth = _view(np.eye(4), K)
    source, _ = _view(T_tgt_src, K)
    return target, source, depth, np.linalg.inv(T_tgt_src).astype(np.float32), K.astype(np.float32)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """Frames 4 and 5 of town_sunny 09 at SIZE: target, source, the target's true depth (sky at
    1 km), the true T_src_tgt and K."""
    root = tmp_path_factory.mktemp("refine")
    seq = open_sequence(str(synth.write_sequence("town_sunny", root, "09", frames=8, size=SIZE, seed=0, workers=1)))
    win = load_window(seq, np.array([4, 5]), SIZE)
    depth = np.asarray(seq.load_depth(5), np.float32)
    gt = np.asarray(seq.gt_poses, np.float64)
    T = np.linalg.inv(gt[4]) @ gt[5]
    return (win["images"][1].astype(np.float32), win["images"][0].astype(np.float32),
            np.where(depth > 0, depth, 1000.0)[..., None], T.astype(np.float32), win["K"].astype(np.float32))


def _perturbed(T, rot_deg=(0.0, 0.0, 0.0), dt=(0.0, 0.0, 0.0)) -> np.ndarray:
    D = np.eye(4)
    D[:3, :3] = cv2.Rodrigues(np.radians(np.asarray(rot_deg, np.float64)))[0]
    D[:3, 3] = dt
    return (T.astype(np.float64) @ D).astype(np.float32)


def _errors(T_est, T_true) -> tuple[float, float]:
    """(rotation error deg, translation error m) of `T_est` against `T_true`.

    The angle is the norm of OpenCV's rotation vector, not the trace's arccos: the float32
    poses' rounding (1e-7 in the trace) is 0.01-0.03 deg through arccos near 1, the size of the
    bounds below."""
    E = np.linalg.inv(np.asarray(T_true, np.float64)) @ np.asarray(T_est, np.float64)
    angle = np.degrees(np.linalg.norm(cv2.Rodrigues(E[:3, :3])[0]))
    return float(angle), float(np.linalg.norm(E[:3, 3]))


_refine = jax.jit(refine_pose, static_argnames=("levels", "iters", "translation", "affine"))


def test_refinement_undoes_a_perturbation_of_the_true_pose(analytic):
    target, source, depth, T, K = analytic
    start = _perturbed(T, (0.4, -0.5, 0.3), (0.0, 0.03, -0.08))  # pitch, yaw, roll; no lateral error
    r0, t0 = _errors(start, T)
    out = _refine(target, source, depth, start, K, levels=2, iters=8, translation=(False, True, True))
    r1, t1 = _errors(out, T)
    assert r0 > 0.7 and r1 < 0.02, (r0, r1)
    assert t1 < 0.05 * t0, (t0, t1)


@pytest.mark.parametrize("fixture, yaw, bound", [("analytic", 2.0, 0.05), ("pair", 1.0, 0.15)])
def test_coarse_levels_reach_a_turn_the_finest_level_alone_misses(fixture, yaw, bound, request):
    # A yaw error of 1-2 deg is 2-4 px at this focal length (111 px): beyond the reach of the
    # bilinear gradient at the images' own size, within it at a quarter of the size.
    target, source, depth, T, K = request.getfixturevalue(fixture)
    start = _perturbed(T, (0.0, yaw, 0.0))
    kw = dict(iters=8, translation=(False, True, True))
    one = _errors(_refine(target, source, depth, start, K, levels=1, **kw), T)[0]
    three = _errors(_refine(target, source, depth, start, K, levels=3, **kw), T)[0]
    assert one > 0.5 * yaw - 0.1 and three < bound, (one, three)


def test_refinement_keeps_the_truth(analytic):
    target, source, depth, T, K = analytic
    r, t = _errors(_refine(target, source, depth, T, K, levels=1, iters=6), T)
    assert r < 0.01 and t < 0.005, (r, t)


def test_refinement_on_a_rendered_pair_gets_closer_to_the_truth(pair):
    # The renderer's frames are not exactly consistent with its depth (one ray per pixel, mip
    # levels): the photometric optimum of this pair lies 0.1-0.2 deg from the truth.
    target, source, depth, T, K = pair
    start = _perturbed(T, (0.4, -0.5, 0.3), (0.0, 0.03, -0.08))
    r0, t0 = _errors(start, T)
    r1, t1 = _errors(_refine(target, source, depth, start, K, levels=2, iters=8, translation=(False, True, True)), T)
    assert r1 < 0.3 and r1 < 0.4 * r0 and t1 < 0.5 * t0, (r0, r1, t0, t1)


def test_refinement_holds_the_lateral_translation_unless_asked(analytic):
    target, source, depth, T, K = analytic
    start = _perturbed(T, (0.0, 0.3, 0.0), (0.05, 0.0, 0.0))
    held = np.asarray(_refine(target, source, depth, start, K, levels=1, iters=6, translation=(False, True, True)))
    # The increment is in the target frame: its x stays 0, so T_0^-1 T keeps x translation 0.
    inc = np.linalg.inv(start.astype(np.float64)) @ held
    assert abs(inc[0, 3]) < 1e-6
    free = _refine(target, source, depth, start, K, levels=1, iters=6)
    assert _errors(free, T)[1] < 0.5 * _errors(start, T)[1]


def test_refinement_sees_through_a_brightness_change(analytic):
    target, source, depth, T, K = analytic
    start = _perturbed(T, (0.3, 0.4, 0.0))
    dimmer = 0.8 * source + 0.02
    kw = dict(levels=2, iters=8, translation=(False, True, True))
    with_gain = _errors(_refine(target, dimmer, depth, start, K, **kw), T)[0]
    without = _errors(_refine(target, dimmer, depth, start, K, affine=False, **kw), T)[0]
    assert with_gain < 0.03 and with_gain < 0.5 * without, (with_gain, without)


def test_untextured_pair_returns_the_start_finite():
    flat = np.full((*SIZE, 3), 0.5, np.float32)
    K = np.array([[100, 0, 95.5], [0, 100, 31.5], [0, 0, 1]], np.float32)
    start = _perturbed(np.eye(4, dtype=np.float32), (0.2, 0.1, 0.0), (0.0, 0.0, 0.5))
    out = np.asarray(_refine(flat, flat, np.full((*SIZE, 1), 10.0, np.float32), start, K, levels=2, iters=4))
    assert np.all(np.isfinite(out))
    assert _errors(out, start)[0] < 1e-3


@pytest.mark.parametrize("fixture", ["analytic", "pair"])
def test_analytic_jacobian_is_jacfwds(fixture, request):
    """`linearize` (the chain rule in closed form) against `jax.jacfwd` of the residuals, away
    from the start (a rotation, a translation, a gain and an offset), and the refined pose with
    either Jacobian."""
    from jaxvo.geometry.refine import linearize, residuals

    target, source, depth, T, K = (jnp.asarray(x) for x in request.getfixturevalue(fixture))
    start = jnp.asarray(_perturbed(np.asarray(T), (0.3, -0.4, 0.2), (0.0, 0.02, -0.05)))
    p = jnp.asarray([0.002, -0.003, 0.001, 0.0, 0.01, 0.02, 0.05, -0.01], jnp.float32)
    J, (r, valid) = linearize(p, target, source, depth, start, K)
    J_ref = jax.jacfwd(lambda q: residuals(q, target, source, depth, start, K)[0])(p)
    r_ref, valid_ref = residuals(p, target, source, depth, start, K)
    np.testing.assert_allclose(r, r_ref, atol=1e-6)
    np.testing.assert_array_equal(valid, valid_ref)
    np.testing.assert_allclose(J, J_ref, atol=1e-5 * float(jnp.abs(J_ref).max()))
    kw = dict(levels=2, iters=6, translation=(False, True, True))
    a = refine_pose(target, source, depth, start, K, jacobian="analytic", **kw)
    b = refine_pose(target, source, depth, start, K, jacobian="autodiff", **kw)
    np.testing.assert_allclose(a, b, atol=1e-5)
    with pytest.raises(ValueError, match="jacobian='hessian'"):
        refine_pose(target, source, depth, start, K, jacobian="hessian")


def test_pixel_weights_of_one_change_nothing_and_of_zero_remove_the_pixels(analytic):
    """`weight`: all ones is the unweighted refinement; with the right half of the target
    weighted 0, what the right half shows takes no part (a corrupted right half gives the same
    pose), while unweighted it moves the pose."""
    target, source, depth, T, K = analytic
    start = _perturbed(T, rot_deg=(0.3, -0.5, 0.2), dt=(0.0, 0.03, -0.05))
    refine = jax.jit(lambda t, w: refine_pose(t, source, depth, start, K, levels=2, weight=w))
    plain = np.asarray(jax.jit(lambda t: refine_pose(t, source, depth, start, K, levels=2))(target))
    np.testing.assert_allclose(np.asarray(refine(target, np.ones_like(depth))), plain, atol=3e-5)  # float order
    w = np.ones_like(depth)
    w[:, SIZE[1] // 2:] = 0.0
    corrupted = target.copy()
    corrupted[:, SIZE[1] // 2:] = np.random.default_rng(0).uniform(size=corrupted[:, SIZE[1] // 2:].shape)
    np.testing.assert_allclose(np.asarray(refine(corrupted, w)), np.asarray(refine(target, w)), atol=1e-6)
    assert np.abs(np.asarray(refine(corrupted, np.ones_like(depth))) - plain).max() > 1e-4


def test_far_weight_by_hand():
    from jaxvo.meta.online import far_weight

    d = jnp.asarray([1.0, 2.0, 4.0, 8.0, 16.0]).reshape(1, 1, 5, 1)  # median 4
    np.testing.assert_allclose(far_weight(d, 1.0)[0, 0, :, 0], [2 * 1 / 5, 2 * 2 / 6, 1.0, 2 * 8 / 12, 2 * 16 / 20],
                               rtol=1e-6)
    np.testing.assert_allclose(far_weight(d, 1e-6), 1.0, rtol=1e-5)


@pytest.mark.parametrize("tilt", [(0.08, -0.05), (0.08, -0.05, 0.03, -0.02, 0.04)])
def test_analytic_jacobian_with_the_depth_tilt_is_jacfwds(analytic, tilt):
    """`linearize` with the depth's tilt, a plane `(cx, cy)` (10 parameters) or a quadratic (13),
    against `jax.jacfwd`."""
    from jaxvo.geometry.refine import linearize, residuals

    target, source, depth, T, K = (jnp.asarray(x) for x in analytic)
    start = jnp.asarray(_perturbed(np.asarray(T), (0.3, -0.4, 0.2), (0.0, 0.02, -0.05)))
    p = jnp.asarray([0.002, -0.003, 0.001, 0.0, 0.01, 0.02, 0.05, -0.01, *tilt], jnp.float32)
    J, (r, _) = linearize(p, target, source, depth, start, K)
    J_ref = jax.jacfwd(lambda q: residuals(q, target, source, depth, start, K)[0])(p)
    assert J.shape == (target.size, 8 + len(tilt))
    np.testing.assert_allclose(r, residuals(p, target, source, depth, start, K)[0], atol=1e-6)
    np.testing.assert_allclose(J, J_ref, atol=1e-5 * float(jnp.abs(J_ref).max()))


def test_depth_tilt_finds_a_tilted_depth_the_fixed_depth_turns_into_rotation(analytic):
    """The target's depth given with a left-right tilt, `D exp(0.15 x)` (15 % too far at the right
    edge, too near at the left): held fixed, the refinement trades it for a wrong rotation; with
    `depth_tilt` it estimates the tilt (returned with `return_tilt`) and the rotation error
    shrinks. With a huge prior weight the tilt stays at zero (the fixed-depth result)."""
    from jaxvo.geometry.refine import refine_level, tilt_basis

    target, source, depth, T, K = analytic
    tilted = depth * np.exp(0.15 * np.asarray(tilt_basis(*SIZE))[..., :1])
    start = _perturbed(T, (0.2, -0.3, 0.1), (0.0, 0.02, -0.05))
    kw = dict(levels=3, iters=10, translation=(False, True, True))
    fixed = _errors(_refine(target, source, tilted, start, K, **kw), T)[0]
    tilt = jax.jit(functools.partial(refine_pose, **kw, depth_tilt=1e-6))
    free = _errors(tilt(target, source, tilted, start, K), T)[0]
    assert fixed > 0.05 and free < 0.2 * fixed, (fixed, free)
    T1, c = refine_level(target, source, tilted, start, K, iters=10, translation=(False, True, True),
                         depth_tilt=1e-6, return_tilt=True)
    assert -0.16 < float(c[0]) < -0.14 and abs(float(c[1])) < 0.01, c  # the tilt undone
    stiff = jax.jit(functools.partial(refine_pose, **kw, depth_tilt=1e3))(target, source, tilted, start, K)
    np.testing.assert_allclose(np.asarray(stiff), np.asarray(_refine(target, source, tilted, start, K, **kw)), atol=1e-4)


def test_quadratic_tilt_finds_a_curved_depth(analytic):
    """`tilt_degree=2`: the depth given with a log-quadratic error across the image (too far at
    both edges) is found, its `x^2` term to 10 %, and the pose comes back closer than with the
    plane alone; the basis's quadratic terms have zero mean over the image."""
    from jaxvo.geometry.refine import refine_level, tilt_basis

    target, source, depth, T, K = analytic
    basis = np.asarray(tilt_basis(*SIZE, terms=5))
    np.testing.assert_allclose(basis[..., 2:].mean(axis=(0, 1)), 0.0, atol=2e-3)
    curved = depth * np.exp(0.2 * basis[..., 2:3])
    start = _perturbed(T, (0.2, -0.3, 0.1), (0.0, 0.02, -0.05))
    kw = dict(iters=10, translation=(False, True, True), depth_tilt=1e-6, return_tilt=True)
    T2, c = refine_level(target, source, curved, start, K, tilt_degree=2, **kw)
    T1, _ = refine_level(target, source, curved, start, K, **kw)
    assert c.shape == (5,) and -0.22 < float(c[2]) < -0.18, c
    assert _errors(T2, T)[0] < 0.5 * _errors(T1, T)[0], (_errors(T2, T), _errors(T1, T))
    with pytest.raises(ValueError, match="tilt_degree=3"):
        refine_level(target, source, curved, start, K, tilt_degree=3, **kw)
