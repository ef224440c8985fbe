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


@pytest.fixture(scope="module")
def loss_task():
    """`bind(cfg, graphdef, **loss) -> Task`: the task of `cfg` with `loss` fields replaced, plain
    LayerNorm (beta = 1) and the state carried after the first frame."""
    import dataclasses

    from jaxvo.meta.task import Task

    def bind(cfg, graphdef, **loss):
        cfg = dataclasses.replace(cfg, loss=dataclasses.replace(cfg.loss, **loss))
        return Task.bind(graphdef, cfg, beta=1.0, carry_index=0)

    return bind
