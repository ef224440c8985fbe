"""Suite-wide settings.

- One persistent XLA compilation cache for the whole run, in a temporary directory that the
  pytest-xdist workers share and the run removes at its end (nothing is left in ~/.cache): many
  modules compile the same micro network's steps (tests/adapt, tests/train), and each program is
  compiled once per run instead of once per module. Set JAXVO_TEST_XLA_CACHE=off to compile
  everything from scratch.
- XLA:CPU's backend (LLVM) optimisation is off, and so are its fusion emitters (fusions are
  emitted the older way): the suite is bound by compile time (hundreds of programs, each run a
  few times on 16x32 images). Level 0 compiles 1.2-2.4x faster while running steps several times
  slower, a loss for users but a gain here (benchmarks/RESULTS.md); at level 0 the fusion
  emitters then take most of what is left (the micro network's first-order meta step: 11.2 ->
  4.2 s, exact 26.8 -> 17.4 s, naive 5.3 -> 2.3 s). The numerics are the same operations; only the
  generated code differs. Set JAXVO_TEST_XLA_OPT=default to test with the flags a user gets. One program is the exception:
  the pretraining tests' shared step, which runs over a hundred steps, compiles at level 2
  through its own `compiler_options` (tests/train/conftest.py).
"""

import os
import shutil
import tempfile

import pytest

if os.environ.get("JAXVO_TEST_XLA_OPT", "0") != "default":
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "")
                               + " --xla_backend_optimization_level=0 --xla_cpu_use_fusion_emitters=false").strip()

# The controller process imports this first and creates the directory; the workers it starts
# inherit the variable and use the same one.
if os.environ.get("JAXVO_TEST_XLA_CACHE", "") == "":
    os.environ["JAXVO_TEST_XLA_CACHE"] = tempfile.mkdtemp(prefix="jaxvo-test-xla-")
    _OWN_CACHE = os.environ["JAXVO_TEST_XLA_CACHE"]
else:
    _OWN_CACHE = None
_CACHE = os.environ["JAXVO_TEST_XLA_CACHE"]
os.environ["JAXVO_XLA_CACHE"] = _CACHE  # the CLI's cache (jaxvo.runtime.enable_compilation_cache)
if _CACHE.lower() != "off":
    import jax

    jax.config.update("jax_compilation_cache_dir", _CACHE)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


def pytest_unconfigure(config):
    if _OWN_CACHE is not None and not hasattr(config, "workerinput"):  # the controller, at the end
        shutil.rmtree(_OWN_CACHE, ignore_errors=True)


@pytest.fixture(scope="module")
def micro_net():
    """The micro config's randomly initialised network on one random window:
    `(cfg, graphdef, params, initial stream state, {'images' (1, N, H, W, 3), 'K' (1, 3, 3)})`."""
    import dataclasses

    import jax
    import jax.numpy as jnp
    import numpy as np

    from jaxvo import config
    from jaxvo.meta.task import initial_state
    from jaxvo.nets import model

    cfg = dataclasses.replace(config.micro(), name="micro")
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), cfg.model)
    m = cfg.model
    rng = np.random.default_rng(0)
    images = jnp.asarray(rng.uniform(size=(1, m.window_len, m.height, m.width, 3)), jnp.float32)
    K = jnp.asarray([[[m.width * 0.8, 0, m.width / 2], [0, m.width * 0.8, m.height / 2], [0, 0, 1]]], jnp.float32)
    return cfg, graphdef, params, initial_state(stats, cfg, 1), {"images": images, "K": K}
