"""The process around the maths: user errors, the compilation cache, the machine and its memory.

One place for what every command, experiment and benchmark needs to say where it ran:

    UserError                  bad input; the CLI prints it as one line and exits 2
    enable_compilation_cache   JAX's persistent cache at $JAXVO_XLA_CACHE (~/.cache/jaxvo/xla)
    step_compiler_options      XLA options for one compiled step on this backend
    machine()                  CPU model, cores, load, device, versions, XLA flags (a JSON dict)
    rss_mb(), peak_rss_mb(),   current, peak and resettable-peak resident memory of this
    hwm_mb()                   process (MiB)

JAX is imported only inside the functions that need it, so `jaxvo eval --help` stays fast.
"""

from __future__ import annotations

import os
import platform
import resource


class UserError(Exception):
    """Bad input from the user: printed as one clear line, exit code 2."""


def enable_compilation_cache() -> str | None:
    """Points JAX's persistent compilation cache at `$JAXVO_XLA_CACHE` (default
    `~/.cache/jaxvo/xla`; `off` disables it), so a second run of the same step starts in seconds
    instead of recompiling. Returns the directory, or None when disabled."""
    path = os.environ.get("JAXVO_XLA_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "jaxvo", "xla"))
    if path.strip().lower() in ("", "0", "off", "none", "false"):
        return None
    import jax

    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    return path


# XLA:CPU's legacy emitters instead of its fusion emitters, for the exact meta step only: 8-12 %
# faster in three paired runs at the shipped config, where the first-order step moved within
# noise (benchmarks/RESULTS.md, "Fusion emitters for the exact meta step").
_CPU_EXACT_META = {"xla_cpu_use_fusion_emitters": False}


def step_compiler_options(*, exact_meta: bool) -> dict:
    """XLA compiler options for one compiled step (`jax.jit(..., compiler_options=...)`).

    Args:
        exact_meta: the step takes the exact meta-gradient (through the inner gradient).

    Returns:
        on a CPU backend, for the exact meta step, the options above; otherwise `{}` (XLA's
        defaults; GPUs are left to be measured).
    """
    import jax

    return dict(_CPU_EXACT_META) if exact_meta and jax.default_backend() == "cpu" else {}


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else `platform.processor()`."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cores() -> int:
    """CPU cores this process may run on (its affinity mask where the OS has one)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def machine() -> dict:
    """The machine, its load and the versions, for every benchmark line and results file."""
    import jax
    import jaxlib
    import numpy as np

    import jaxvo

    dev = jax.devices()[0]
    return {
        "machine": cpu_model(), "cores": cores(), "loadavg": [round(x, 2) for x in os.getloadavg()],
        "platform": dev.platform, "device": str(dev.device_kind), "devices": jax.device_count(),
        "jax": jax.__version__, "jaxlib": jaxlib.__version__, "jaxvo": jaxvo.__version__, "numpy": np.__version__,
        "python": platform.python_version(), "os": platform.platform(), "xla_flags": os.environ.get("XLA_FLAGS", ""),
    }


def peak_rss_mb() -> float:
    """Peak resident memory of this process (MiB; `ru_maxrss`, compiles included)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _status_mb(field: str) -> float | None:
    """A `kB` field of /proc/self/status (VmRSS, VmHWM) in MiB; None off Linux."""
    try:
        with open("/proc/self/status") as f:
            return next(float(line.split()[1]) for line in f if line.startswith(field + ":")) / 1024.0
    except (OSError, StopIteration):
        return None


def rss_mb() -> float:
    """Current resident memory (MiB, VmRSS); the running peak where /proc is missing."""
    mb = _status_mb("VmRSS")
    return peak_rss_mb() if mb is None else mb


def hwm_mb() -> float | None:
    """The resident high-water mark (MiB, VmHWM; resettable through /proc/self/clear_refs); None off Linux."""
    return _status_mb("VmHWM")
