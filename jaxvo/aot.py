"""Compiled steps kept under jaxvo's own key, so that a later process starts without tracing.

JAX's persistent compilation cache keys on the lowered program, so even a warm process traces
and lowers a step before it can look it up (2-4 s for an online learning step on 2 cores). This
module keeps the compiled executable itself (`jax.experimental.serialize_executable`) under a key
computed from what determines the program without tracing it:

    the caller's parts   (for an online step: mode, first-order and the config sections it
                          reads; the network's structure is a function of `cfg.model`, see
                          `jaxvo.nets.model.init`)
    the arguments        (tree structure, shapes, dtypes, weak types)
    jaxvo's source       (a hash of every `.py` file of the package, so any code change misses)
    the toolchain        (jax, jaxlib, backend platform and version, device kind, XLA_FLAGS,
                          x64 and default matmul precision)

    step = aot.cached(fn, name="naive", parts={"cfg": ...}, donate_argnums=0)
    state, out = step(state, window)   # first call: load <key>.xla, or compile and save it

The files live in `<jax_compilation_cache_dir>/jaxvo-aot/`, i.e. only where the persistent cache
is enabled (`jaxvo.runtime.enable_compilation_cache`; `JAXVO_XLA_CACHE=off` disables both).
They are written atomically; one that cannot be read is recompiled and replaced, with a
warning. Like JAX's own cache, a file there is trusted code: it is loaded with pickle.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import pickle
import re
import warnings
from pathlib import Path
from typing import Any

import jax

from jaxvo.atomic import write_atomic

FORMAT = 1  # bump when the file layout below changes


@functools.cache
def source_hash() -> str:
    """sha256 over the package's Python sources (relative path and bytes, in sorted order)."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def directory() -> Path | None:
    """`<jax_compilation_cache_dir>/jaxvo-aot`, or None when the persistent cache is off."""
    root = jax.config.jax_compilation_cache_dir
    return Path(root) / "jaxvo-aot" if root else None


def _toolchain() -> dict:
    import jaxlib

    dev = jax.devices()[0]
    return {"jax": jax.__version__, "jaxlib": jaxlib.__version__, "platform": dev.platform,
            "platform_version": dev.client.platform_version, "device": dev.device_kind,
            "devices": jax.device_count(), "xla_flags": os.environ.get("XLA_FLAGS", ""),
            "x64": bool(jax.config.jax_enable_x64), "precision": str(jax.config.jax_default_matmul_precision)}


def _signature(args: tuple) -> str:
    """The arguments' tree structure, shapes and dtypes (what a compiled program is specialised on)."""
    leaves, tree = jax.tree.flatten(args)
    shapes = [(tuple(x.shape), str(x.dtype), bool(getattr(x, "weak_type", False))) for x in map(jax.typeof, leaves)]
    return f"{tree}|{shapes}"


def _call_key(args: tuple) -> tuple:
    """What `_signature` says, as a hashable tuple built without `jax.typeof` or formatting: the
    per-call lookup of a held executable (about 0.1 ms for an online step's 200 leaves, where
    `_signature` takes 1 ms)."""
    leaves, tree = jax.tree.flatten(args)
    return tree, tuple((x.shape, x.dtype, x.weak_type) if isinstance(x, jax.Array) else str(jax.typeof(x))
                       for x in leaves)


def key(name: str, parts: Any, args: tuple) -> str:
    """The file key of `name`'s program for `args` (hex sha256)."""
    blob = json.dumps({"format": FORMAT, "name": name, "parts": parts, "args": _signature(args),
                       "source": source_hash(), "toolchain": _toolchain()}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


def _load(path: Path):
    from jax.experimental import serialize_executable

    with open(path, "rb") as f:
        payload, in_tree, out_tree = pickle.load(f)
    return serialize_executable.deserialize_and_load(payload, in_tree, out_tree)


def _save(path: Path, compiled) -> None:
    from jax.experimental import serialize_executable

    try:
        blob = pickle.dumps(serialize_executable.serialize(compiled))
    except (ValueError, NotImplementedError, TypeError, pickle.PicklingError) as e:
        warnings.warn(f"jaxvo.aot: {path.name} not kept ({type(e).__name__}: {e}); the next process compiles again",
                      stacklevel=3)
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, blob)


def _file(folder: Path, name: str, digest: str) -> Path:
    return folder / f"{_readable(name)}-{digest[:32]}.xla"


def _readable(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-")


class Cached:
    """`fn` jitted and compiled once per argument signature, its executable kept in and loaded
    from `directory()` (module docstring).

    Each signature's program is its own `jax.jit` named `<name>-<key>`: a distinct name for each
    distinct program. Two different programs under one module name in one process, with the
    persistent cache on, serialize the second one without kernels it shares with the first
    (XLA:CPU, jax 0.10.2: loading it fails with `Function ..._fusion.3 not found`); equal
    programs still get equal names, so JAX's own cache shares them as before.

    Attributes:
        loads, compiles: how many executables this object loaded from files / compiled itself.
    """

    def __init__(self, fn, *, name: str, parts: Any, **jit_kwargs):
        self.fn, self.name, self.parts, self.jit_kwargs = fn, name, parts, jit_kwargs
        self._executables: dict[tuple, Any] = {}  # by `_call_key`
        self.loads = self.compiles = 0
        functools.update_wrapper(self, fn)

    def program(self, *args):
        """The `jax.jit` of `fn` for `args`' signature, named `<name>-<key>` (to trace or lower)."""
        digest = key(self.name, self.parts, args)

        def program(*a):
            return self.fn(*a)

        program.__name__ = program.__qualname__ = f"{self.name}-{digest[:12]}"
        return jax.jit(program, **self.jit_kwargs), digest

    def __call__(self, *args):
        sig = _call_key(args)
        exe = self._executables.get(sig)
        if exe is None:
            exe = self._executables[sig] = self._get(args)
        return exe(*args)

    def _get(self, args):
        jitted, digest = self.program(*args)
        folder = directory()
        path = None if folder is None else _file(folder, self.name, digest)
        if path is not None and path.exists():
            try:
                exe = _load(path)
                self.loads += 1
                return exe
            except Exception as e:  # noqa: BLE001  (a damaged or foreign file: recompile it)
                warnings.warn(f"jaxvo.aot: could not load {path} ({type(e).__name__}: {e}); compiling it again",
                              stacklevel=3)
        exe = jitted.trace(*args).lower().compile()
        self.compiles += 1
        if path is not None:
            _save(path, exe)
        return exe

    def _cache_size(self) -> int:
        """Executables held (loaded or compiled), as `jax.jit`'s own count of compiled entries."""
        return len(self._executables)


def cached(fn, *, name: str, parts: Any, **jit_kwargs) -> Cached:
    """`Cached(fn, ...)`: `fn` under `jax.jit(**jit_kwargs)`, its executables kept and loaded."""
    return Cached(fn, name=name, parts=parts, **jit_kwargs)
