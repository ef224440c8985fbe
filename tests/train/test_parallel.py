"""Data parallelism: one step on two emulated CPU devices equals the single-device step.

The 2-device step runs in a subprocess because the device count is fixed when XLA starts
(`XLA_FLAGS=--xla_force_host_platform_device_count=2`); the single-device step runs here, on
the shared trace-counting step (tests/train/conftest.py). Standard objective, tiny config.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import jax
import numpy as np

from jaxvo.config import override, tiny, train_stride
from jaxvo.train import parallel, pretrain
from jaxvo.train import state as state_lib

SCRIPT = textwrap.dedent("""
    import sys
    import jax, numpy as np
    sys.path.insert(0, sys.argv[2])
    from test_parallel import fixed_batch
    from jaxvo.config import override, tiny
    from jaxvo.train import parallel, pretrain, state as state_lib

    assert len(jax.devices()) == 2, jax.devices()
    cfg = pretrain.step_config(override(tiny(), ["train.objective=naive"]))
    mesh = parallel.make_mesh()
    graphdef, state = state_lib.create(cfg)
    state = parallel.replicate(state, mesh)
    batch = parallel.shard_batch(fixed_batch(cfg), mesh)
    assert len(batch["images"].sharding.device_set) == 2
    state, metrics = pretrain.train_step(state, batch, cfg=cfg, graphdef=graphdef)
    leaves = jax.tree.leaves((state.params, state.source_stats))
    assert all(x.sharding.is_fully_replicated and len(x.sharding.device_set) == 2 for x in leaves)
    np.savez(sys.argv[1], loss=metrics["loss"], grad_norm=metrics["grad_norm"],
             *[np.asarray(x) for x in leaves])
""")


def fixed_batch(cfg):
    """A deterministic random batch at the config's shapes."""
    rng = np.random.default_rng(0)
    n, b = cfg.model.window_len + train_stride(cfg), cfg.train.batch_size
    images = rng.uniform(0, 1, (b, n, cfg.model.height, cfg.model.width, 3)).astype(np.float32)
    K = np.tile(np.array([[50.0, 0, 48], [0, 50, 16], [0, 0, 1]], np.float32), (b, 1, 1))
    return {"images": images, "K": K}


def test_two_device_step_matches_single_device(tmp_path, step):
    """The 2-device step (subprocess) against the single-device step of this process."""
    out = tmp_path / "two.npz"
    # Added to the suite's flags (tests/conftest.py: LLVM optimisation off, the compile is most of the cost).
    flags = (os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2").strip()
    env = {**os.environ, "XLA_FLAGS": flags, "JAX_PLATFORMS": "cpu"}
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT, str(out), os.path.dirname(__file__)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    cfg = pretrain.step_config(override(tiny(), ["train.objective=naive"]))
    mesh = parallel.make_mesh()
    graphdef, state = state_lib.create(cfg)
    state, metrics = step(parallel.replicate(state, mesh), parallel.shard_batch(fixed_batch(cfg), mesh),
                          cfg=cfg, graphdef=graphdef)
    one = [np.asarray(x) for x in jax.tree.leaves((state.params, state.source_stats))]
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-3000:]
    two = np.load(out)
    np.testing.assert_allclose(two["loss"], metrics["loss"], rtol=1e-5)
    np.testing.assert_allclose(two["grad_norm"], metrics["grad_norm"], rtol=1e-4)
    # Adam's first update is lr * g / (|g| + eps): for a near-zero gradient entry the reordered
    # all-reduce sum can move it by a fraction of lr, so params are compared at 0.2 lr.
    diffs = []
    for i, a in enumerate(one):
        b = two[f"arr_{i}"]
        np.testing.assert_allclose(b, a, rtol=1e-4, atol=0.2 * cfg.train.lr)
        diffs.append(np.abs(b - a).ravel())
    assert np.median(np.concatenate(diffs)) < 1e-8


def test_distributed_initialize_only_when_env_is_set(monkeypatch):
    calls = []
    monkeypatch.setattr(parallel.jax.distributed, "initialize", lambda **kw: calls.append(kw))
    assert parallel.maybe_initialize_distributed({}) is False and calls == []
    env = {"JAX_COORDINATOR_ADDRESS": "10.0.0.1:1234", "JAX_NUM_PROCESSES": "2", "JAX_PROCESS_ID": "1"}
    monkeypatch.setattr(parallel.jax.distributed, "is_initialized", lambda: False)
    assert parallel.maybe_initialize_distributed(env) is True
    assert calls == [{"coordinator_address": "10.0.0.1:1234", "num_processes": 2, "process_id": 1}]


def test_batch_must_split_over_devices():
    import pytest

    import types

    assert parallel.local_batch_size(4, parallel.make_mesh()) == 4  # one process loads it all
    with pytest.raises(ValueError, match="multiple of the 2 devices"):
        parallel.local_batch_size(3, types.SimpleNamespace(devices=np.zeros(2)))
