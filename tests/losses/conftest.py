"""Shared settings of the loss tests."""

import pytest

# `config.override` assignments of a micro network that keeps every part (ConvLSTM, aligned LN,
# MaskNet, 2 scales) and compiles a window loss with its gradient in seconds.
MICRO = ["model.height=16", "model.width=32", "model.depth_channels=(2, 4)", "model.depth_kernels=(3, 3)",
         "model.pose_channels=(2, 4)", "model.pose_kernels=(3, 3)", "model.pose_hidden=4",
         "model.mask_channels=(2, 4)", "model.mask_kernels=(3, 3)"]


@pytest.fixture
def micro():
    return list(MICRO)
