"""Synthetic trajectories and random transforms for the evaluation tests."""

from __future__ import annotations

import pathlib

import numpy as np

from jaxvo.poses import se3
from jaxvo.poses.se3 import chain_relative, relative_poses

REAL = pathlib.Path(__file__).resolve().parents[1] / "data" / "real"  # copied benchmark files


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation matrix."""
    q = rng.normal(size=4)
    return se3.quat_to_matrix(q)


def random_rigid(rng: np.random.Generator, scale: float = 5.0) -> np.ndarray:
    """A random `(4, 4)` rigid transform."""
    T = np.eye(4)
    T[:3, :3] = random_rotation(rng)
    T[:3, 3] = rng.normal(scale=scale, size=3)
    return T


def synthetic_drive(n: int = 400, seed: int = 0, speed: float = 1.0) -> np.ndarray:
    """A smooth car-like trajectory `(n, 4, 4)`: forward along camera z, slow yaw, small noise.

    Consecutive frames are about `speed` m apart, so n frames cover about n * speed m.
    """
    rng = np.random.default_rng(seed)
    rel = np.tile(np.eye(4), (n - 1, 1, 1))
    yaw = 0.03 * np.sin(np.arange(n - 1) / 25.0) + rng.normal(scale=0.002, size=n - 1)
    c, s = np.cos(yaw), np.sin(yaw)
    rel[:, 0, 0], rel[:, 0, 2], rel[:, 2, 0], rel[:, 2, 2] = c, s, -s, c
    rel[:, :3, 3] = np.stack([rng.normal(scale=0.01, size=n - 1),
                              rng.normal(scale=0.005, size=n - 1),
                              speed + rng.normal(scale=0.02, size=n - 1)], axis=1)
    return chain_relative(rel)


def perturb(poses: np.ndarray, seed: int = 1, sigma_t: float = 0.05,
            sigma_r: float = 0.002) -> np.ndarray:
    """An 'estimate': the relative motions of `poses` with noise, chained again."""
    rng = np.random.default_rng(seed)
    rel = relative_poses(poses)
    noise = np.tile(np.eye(4), (len(rel), 1, 1))
    for k in range(len(rel)):
        axis_angle = rng.normal(scale=sigma_r, size=3)
        theta = np.linalg.norm(axis_angle)
        q = np.concatenate([np.sin(theta / 2) * axis_angle / max(theta, 1e-12),
                            [np.cos(theta / 2)]])
        noise[k, :3, :3] = se3.quat_to_matrix(q)
        noise[k, :3, 3] = rng.normal(scale=sigma_t, size=3)
    return chain_relative(rel @ noise, poses[0])
