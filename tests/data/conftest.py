"""Shared tiny synthetic datasets, rendered once per test session into a temporary directory."""

from __future__ import annotations

import pytest

from jaxvo.data import synth

SIZE = (32, 96)


@pytest.fixture(scope="session")
def kitti_root(tmp_path_factory):
    """A KITTI-layout root with town_sunny sequence 00 (12 frames at 32x96)."""
    root = tmp_path_factory.mktemp("kitti")
    synth.write_sequence("town_sunny", root, "00", frames=12, size=SIZE, seed=3, workers=1)
    return root


@pytest.fixture(scope="session")
def tum_dir(tmp_path_factory):
    """A TUM-layout sequence of room_handheld (12 frames at 32x96)."""
    root = tmp_path_factory.mktemp("tum")
    return synth.write_sequence("room_handheld", root, "00", frames=12, size=SIZE, seed=3, workers=1)
