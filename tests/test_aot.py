"""`jaxvo.aot`: executables kept under jaxvo's own key and loaded without tracing, in this
process and in a fresh one (where a program with LAPACK custom calls used to crash), a key that
changes with what changes the program, damaged files recompiled, and nothing kept without a
cache directory."""

import dataclasses
import json
import os
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxvo import aot, config
from jaxvo.meta.online import init_online_state, make_step
from jaxvo.nets import model

# The micro network (`config.micro()`: every part, one scale, 16x32), as in tests/adapt.
CFG = dataclasses.replace(config.micro(), name="tiny-micro")


@pytest.fixture
def cache_dir(tmp_path):
    """A fresh persistent-cache directory for one test (the suite's shared one restored after)."""
    before = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", str(tmp_path))
    yield tmp_path
    jax.config.update("jax_compilation_cache_dir", before)


def _fn(scale):
    return lambda s, x: (s * scale, {"y": jnp.sin(x).sum()})


def _args():
    return jnp.arange(3.0), jnp.ones((4, 4))


def test_second_object_loads_what_the_first_compiled(cache_dir):
    first = aot.cached(_fn(2.0), name="double", parts={"k": 1}, donate_argnums=0)
    out = first(*_args())
    assert (first.compiles, first.loads) == (1, 0)
    files = list((cache_dir / "jaxvo-aot").glob("double-*.xla"))
    assert len(files) == 1
    second = aot.cached(_fn(2.0), name="double", parts={"k": 1}, donate_argnums=0)
    again = second(*_args())
    assert (second.compiles, second.loads) == (0, 1)
    jax.tree.map(np.testing.assert_array_equal, again, out)
    second(*_args())  # a held executable: no second load
    assert (second.compiles, second.loads, second._cache_size()) == (0, 1, 1)


def test_key_changes_with_parts_shapes_and_name(cache_dir):
    s, x = _args()
    base = aot.key("f", {"k": 1}, (s, x))
    assert aot.key("f", {"k": 1}, (s, x)) == base
    assert aot.key("f", {"k": 2}, (s, x)) != base
    assert aot.key("g", {"k": 1}, (s, x)) != base
    assert aot.key("f", {"k": 1}, (s, jnp.ones((4, 5)))) != base
    assert aot.key("f", {"k": 1}, (s, x.astype(jnp.bfloat16))) != base
    assert aot.key("f", {"k": 1}, ((s,), x)) != base  # tree structure
    # A different program under the same name and parts is the caller's error, so parts must
    # name what the program depends on: make_step's hold the whole config.
    f = aot.cached(_fn(3.0), name="f", parts={"k": 3})
    np.testing.assert_array_equal(f(*_args())[0], 3.0 * np.arange(3.0))


def test_damaged_file_is_recompiled_with_a_warning(cache_dir):
    aot.cached(_fn(2.0), name="double", parts={})(*_args())
    (path,) = (cache_dir / "jaxvo-aot").glob("double-*.xla")
    path.write_bytes(b"not an executable")
    fresh = aot.cached(_fn(2.0), name="double", parts={})
    with pytest.warns(UserWarning, match="could not load .*double-.*compiling it again"):
        out = fresh(*_args())
    np.testing.assert_array_equal(out[0], 2.0 * np.arange(3.0))
    assert (fresh.compiles, fresh.loads) == (1, 0)
    assert aot.cached(_fn(2.0), name="double", parts={})(*_args())[1]["y"] == out[1]["y"]  # rewritten, loadable


def test_no_cache_directory_keeps_nothing(tmp_path):
    before = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", None)
    try:
        f = aot.cached(_fn(2.0), name="double", parts={})
        np.testing.assert_array_equal(f(*_args())[0], 2.0 * np.arange(3.0))
        assert (f.compiles, f.loads) == (1, 0) and aot.directory() is None
    finally:
        jax.config.update("jax_compilation_cache_dir", before)


def test_source_hash_covers_the_package():
    h = aot.source_hash()
    assert len(h) == 64 and h == aot.source_hash()


# A fresh process: builds the micro model's online step, runs it on fixed inputs, prints the
# pose and how the executable was obtained. The second run must load it, without tracing.
_CHILD = textwrap.dedent("""
    import dataclasses, json, sys
    import jax, jax.numpy as jnp, numpy as np
    jax.config.update("jax_compilation_cache_dir", sys.argv[1])
    sys.path.insert(0, sys.argv[2])
    from test_aot import CFG, _online_inputs
    from jaxvo.meta import online
    traces = []
    check = online._check_window  # runs once per trace of any step: counts them
    online._check_window = lambda *a: (traces.append(1), check(*a))[1]
    from jaxvo.meta.online import make_step
    graphdef, state, window = _online_inputs(sys.argv[3])
    step = make_step(graphdef, CFG, online=sys.argv[3])
    state, out = step(state, window)
    print(json.dumps({"pose": np.asarray(out["T_prev_cur"]).tolist(), "loss": float(out["loss"]),
                      "loads": step.loads, "compiles": step.compiles, "traces": len(traces)}))
""")


def _online_inputs(online):
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), CFG.model)
    m = CFG.model
    rng = np.random.default_rng(0)
    window = {"images": jnp.asarray(rng.random((1, m.window_len, m.height, m.width, 3)), jnp.float32),
              "K": jnp.asarray([[[20.0, 0, 15.5], [0, 20.0, 7.5], [0, 0, 1]]], jnp.float32)}
    return graphdef, init_online_state(params, stats, CFG, online=online), window


def test_online_step_has_no_custom_calls():
    """A loaded executable runs before anything in its process has lowered a LAPACK call
    (jaxlib initialises LAPACK when it lowers one), so the steps must hold none: K^-1 is
    closed-form (`geometry.camera.inverse_intrinsics`)."""
    graphdef, state, window = _online_inputs("none")
    step = make_step(graphdef, CFG, online="none")
    jitted, _ = step.program(state, window)
    assert "custom_call" not in jitted.trace(state, window).lower().as_text()


def test_fresh_process_loads_the_step_without_tracing(tmp_path):
    """The frozen step (its loss warps with K^-1, as every mode's does) in two fresh processes."""
    online = "none"
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    here = os.path.dirname(__file__)
    runs = [json.loads(subprocess.run([sys.executable, "-c", _CHILD, str(tmp_path), here, online], env=env,
                                      capture_output=True, text=True, check=True).stdout.strip().splitlines()[-1])
            for _ in range(2)]
    assert (runs[0]["compiles"], runs[0]["loads"], runs[0]["traces"]) == (1, 0, 1)
    assert (runs[1]["compiles"], runs[1]["loads"], runs[1]["traces"]) == (0, 1, 0)
    np.testing.assert_array_equal(runs[1]["pose"], runs[0]["pose"])
    assert runs[1]["loss"] == runs[0]["loss"]
