"""The road plane's normal from depth and the attitude filter (jaxvo/poses/ground.py)."""

from __future__ import annotations

import numpy as np
import pytest

from jaxvo.poses import se3
from jaxvo.poses.ground import ground_normal, hold_attitude, hold_trajectory

K = np.array([[111.2, 0.0, 93.5], [0.0, 122.4, 31.1], [0.0, 0.0, 1.0]])  # town's 64x192 camera
H, W = 64, 192


def _rot(axis: int, deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    i, j = [a for a in range(3) if a != axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _plane_depth(up: np.ndarray, height: float = 1.65) -> np.ndarray:
    """`(H, W)` depth (camera z) of the plane `up . X = -height` (the road, `height` below the
    camera along `up`); 0 where a pixel's ray misses it (above the horizon)."""
    v, u = np.mgrid[0:H, 0:W]
    rays = np.stack([(u + 0.5 - K[0, 2]) / K[0, 0], (v + 0.5 - K[1, 2]) / K[1, 1], np.ones((H, W))], -1)
    denom = rays @ up
    with np.errstate(divide="ignore"):
        z = np.where(denom < -1e-6, -height / denom, 0.0)
    return z


def test_ground_normal_recovers_a_tilted_road_through_outliers():
    """A camera pitched 3 deg and rolled 1.5 deg over a flat road: the normal from the bottom rows
    agrees with the true up to 0.01 deg, and to 0.05 deg with the back of a car 6 m ahead in
    the lower image (0.49 deg for an unweighted fit); at any depth scale."""
    up = _rot(2, 1.5) @ _rot(0, 3.0) @ np.array([0.0, -1.0, 0.0])
    depth = _plane_depth(up)
    n = ground_normal(depth, K)
    assert n[1] < 0 and abs(np.linalg.norm(n) - 1) < 1e-12
    assert np.degrees(np.arccos(min(n @ up, 1.0))) < 0.01
    np.testing.assert_allclose(ground_normal(7.0 * depth, K), n, atol=1e-12)
    car = depth.copy()
    car[48:56, 60:120] = np.minimum(car[48:56, 60:120], 6.0)  # the back of a car 6 m ahead
    n_car = ground_normal(car, K)
    assert np.degrees(np.arccos(min(n_car @ up, 1.0))) < 0.05
    unweighted = np.linalg.eigh(np.cov(_points(car).T))[1][:, 0]
    assert abs(unweighted @ up) < np.cos(np.radians(0.3))  # without its weights the car tilts the plane (0.49 deg)


def _points(depth: np.ndarray) -> np.ndarray:
    v, u = np.mgrid[int(round(0.6 * H)):H, 0:W]
    d = depth[int(round(0.6 * H)):]
    return np.stack([(u + 0.5 - K[0, 2]) / K[0, 0] * d, (v + 0.5 - K[1, 2]) / K[1, 1] * d, d], -1).reshape(-1, 3)


def test_ground_normal_of_an_invalid_depth_is_none():
    assert ground_normal(np.full((H, W), np.nan), K) is None
    assert ground_normal(np.zeros((H, W)), K) is None
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        ground_normal(np.ones((1, H, W)), K)


def _drive(n: int, rng) -> np.ndarray:
    """A car's trajectory over a flat road: yaw turns, suspension pitch and roll of +-0.5 deg,
    1 m steps forward."""
    poses = [np.eye(4)]
    yaw = np.cumsum(rng.normal(0.0, 0.5, n))
    for k in range(1, n):
        R = _rot(1, yaw[k]) @ _rot(0, 0.5 * np.sin(0.7 * k)) @ _rot(2, 0.5 * np.cos(0.4 * k))
        t = poses[-1][:3, 3] + poses[-1][:3, :3] @ np.array([0.0, 0.0, 1.0])
        poses.append(se3.from_rt(R, t))
    return np.stack(poses)


def _up_error_deg(T: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Angle between the world's up (-y) and where each pose puts its frame's true road normal."""
    placed = np.einsum("nij,nj->ni", T[:, :3, :3], normals)
    return np.degrees(np.arccos(np.clip(-placed[:, 1], -1.0, 1.0)))


def _yaw(T: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(T[:, 0, 2], T[:, 2, 2]))


def test_a_pitch_bias_stops_accumulating_and_the_yaw_is_kept():
    """Relative poses with a pitch bias of 0.03 deg a frame (fog's) drift 18 deg in 600 frames;
    held to the true road normals the drift stays near bias / gain, and at gain 1 the attitude
    is the truth's. The heading follows the truth's and the step lengths are the chain's."""
    rng = np.random.default_rng(0)
    truth = _drive(600, rng)
    rel = se3.relative_poses(truth)
    rel[:, :3, :3] = rel[:, :3, :3] @ _rot(0, 0.03)
    biased = se3.chain_relative(rel)
    normals = -truth[:, 1, :3]  # the world up (-y) in each camera: the rows of R^T, i.e. R's row 1
    assert _up_error_deg(biased, normals)[-1] > 15.0
    held = hold_trajectory(biased, list(normals), 0.02)
    assert _up_error_deg(held, normals).max() < 1.1 * 0.03 / 0.02
    np.testing.assert_allclose(_up_error_deg(hold_trajectory(biased, list(normals), 1.0), normals), 0.0, atol=1e-5)
    heading_error = (_yaw(held) - _yaw(truth) + 180.0) % 360.0 - 180.0
    assert np.abs(heading_error).max() < 0.01  # the turns are the chain's (biased: 0.32 deg off, read in its tilted frame)
    steps = lambda T: np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1)  # noqa: E731
    np.testing.assert_allclose(steps(held), steps(biased), atol=1e-9)


def test_the_filter_step_by_step_and_a_missing_normal():
    """`hold_attitude` is what `hold_trajectory` applies frame by frame; a frame without a
    normal passes its pose and the world's up unchanged; the first frame's normal is the up."""
    rng = np.random.default_rng(1)
    truth = _drive(20, rng)
    normals = list(-truth[:, 1, :3] + rng.normal(0, 0.01, (20, 3)))
    normals = [n / np.linalg.norm(n) for n in normals]
    T0, s = hold_attitude(truth[0], normals[0], None, 0.3)
    np.testing.assert_array_equal(T0, truth[0])
    np.testing.assert_allclose(s, normals[0])
    T, s2 = hold_attitude(truth[5], None, s, 0.3)
    np.testing.assert_array_equal(T, truth[5])
    assert s2 is s
    T, s3 = hold_attitude(truth[5], normals[5], s, 0.3)
    assert s3 is s and not np.allclose(T, truth[5], atol=1e-9)
    normals[7] = None
    held = hold_trajectory(truth, normals, 0.3)
    rel = se3.relative_poses(truth)
    np.testing.assert_allclose(held[7, :3, :3], held[6, :3, :3] @ rel[6, :3, :3], atol=1e-12)
