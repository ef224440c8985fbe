"""Shared fixtures of the pretraining tests."""

import chex
import jax
import pytest

from jaxvo.train import pretrain


@pytest.fixture(scope="session")
def step():
    """`pretrain.train_step` that fails on a second trace: every tiny standard-objective test
    goes through it, so the step is checked to compile once across runs, resumption, changed
    `train.steps` and the 2-device comparison's single-device half."""
    chex.clear_trace_counter()
    counted = chex.assert_max_traces(pretrain.step_fn, n=1)
    return jax.jit(counted, static_argnames=("cfg", "graphdef"), donate_argnums=0)
