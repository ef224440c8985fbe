"""Shared fixtures of the pretraining tests."""

import chex
import jax
import pytest

from jaxvo.config import override, tiny
from jaxvo.train import pretrain

# The tiny standard-objective runs of test_pretrain.py and test_resume_exact.py.
STEPS = 30
SET = ["train.objective=naive", "train.checkpoint_every=10"]


def run_cfg(steps, extra=()):
    return override(tiny(), SET + [f"train.steps={steps}", *extra])


@pytest.fixture(scope="session")
def step():
    """`pretrain.train_step` that fails on a second trace: every tiny standard-objective test
    goes through it, so the step is checked to compile once across runs, resumption, changed
    `train.steps` and the 2-device comparison's single-device half."""
    chex.clear_trace_counter()
    counted = chex.assert_max_traces(pretrain.step_fn, n=1)
    # This one program runs a hundred steps or more, so it is the exception to the suite's LLVM
    # level 0 (tests/conftest.py): level 2 compiles it in 9 s more and runs a step in 155 ms
    # instead of 1,040 ms (tiny, batch 2, 32x96).
    return jax.jit(counted, static_argnames=("cfg", "graphdef"), donate_argnums=0,
                   compiler_options={"xla_backend_optimization_level": 2})


@pytest.fixture(scope="session")
def full_run(tmp_path_factory, step):
    """An uninterrupted 30-step run: `(run_dir, final TrainState on the host)`."""
    run = tmp_path_factory.mktemp("full") / "run"
    final = pretrain.pretrain(run_cfg(STEPS), run, progress=False, step=step)
    return run, jax.device_get(final)
