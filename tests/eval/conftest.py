"""Shared fixtures for the evaluation tests: the real reference trajectories, read once."""

from __future__ import annotations

import warnings

import pytest

from jaxvo.poses import files

from .helpers import REAL


@pytest.fixture(scope="session")
def kitti00():
    """KITTI 00 ground truth and the S-PTAM estimate, `(4541, 4, 4)` each."""
    return (files.read_kitti(REAL / "KITTI_00_gt.txt"),
            files.read_kitti(REAL / "KITTI_00_SPTAM.txt"))


@pytest.fixture(scope="session")
def fr2desk():
    """TUM fr2/desk ground truth and the ORB-SLAM estimate, as `Trajectory`s."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the ground truth has one repeated stamp
        gt = files.read_tum(REAL / "fr2_desk_groundtruth.txt")
    return gt, files.read_tum(REAL / "fr2_desk_ORB.txt")
