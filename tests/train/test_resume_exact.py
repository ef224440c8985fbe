"""A run stopped between two checkpoints and resumed reaches the uninterrupted run's state bit for bit.

The interrupted run raises from its step after 15 steps, 5 past the checkpoint at step 10 and
5 before the next one; the resumed run restarts from step 10 (the 5 unsaved steps are lost and
redone) and must end with parameters, optimizer state and F_s *equal* to the uninterrupted
30-step run's (`full_run`, shared with test_pretrain.py through conftest.py), on CPU: the data
order resumes (`skip_batches`) and the step is deterministic. The metrics log holds each step
once, the redone ones with the uninterrupted run's values.
"""

from __future__ import annotations

import json

import chex
import jax
import numpy as np
import pytest

from jaxvo.config import override, tiny
from jaxvo.train import pretrain

STEPS, STOP = 30, 15  # checkpoints every 10: stopped between 10 and 20


def run_cfg(steps):
    """The config of conftest.py's `full_run`."""
    return override(tiny(), ["train.objective=naive", "train.checkpoint_every=10", f"train.steps={steps}"])


class Interrupted(RuntimeError):
    pass


@pytest.fixture(scope="module")
def resumed(tmp_path_factory, step):
    run = tmp_path_factory.mktemp("interrupted") / "run"
    taken = []

    def crashing(state, batch, **kw):
        if len(taken) == STOP:
            raise Interrupted(f"stopped after {STOP} steps")
        taken.append(int(state.step))
        return step(state, batch, **kw)

    with pytest.raises(Interrupted):
        pretrain.pretrain(run_cfg(STEPS), run, progress=False, step=crashing)
    saved = sorted(int(p.name) for p in run.iterdir() if p.name.isdigit())
    final = pretrain.pretrain(run_cfg(STEPS), run, progress=False, step=step)
    return run, saved, taken, jax.device_get(final)


def test_interrupted_between_checkpoints(resumed):
    _, saved, taken, _ = resumed
    assert taken == list(range(STOP)) and saved == [10]


def test_resumed_state_equals_uninterrupted(resumed, full_run):
    _, _, _, final = resumed
    _, ref = full_run
    assert int(final.step) == int(ref.step) == STEPS
    chex.assert_trees_all_equal(final.params, ref.params)
    chex.assert_trees_all_equal(final.opt_state, ref.opt_state)
    chex.assert_trees_all_equal(final.source_stats, ref.source_stats)


def test_metrics_log_each_step_once_with_the_uninterrupted_values(resumed, full_run):
    rows = [json.loads(line) for line in (resumed[0] / "metrics.jsonl").read_text().splitlines()]
    ref = [json.loads(line) for line in (full_run[0] / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == list(range(1, STEPS + 1))
    np.testing.assert_array_equal([r["loss"] for r in rows], [r["loss"] for r in ref[:STEPS]])
