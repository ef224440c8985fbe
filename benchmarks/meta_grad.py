"""Benchmark: forward, plain training step, exact and first-order meta-steps (Eq. 3).

Prints JSON lines, each with the machine, versions and shapes:

- `fma_peak`: the measured f32 matmul peak, `(S, S) @ (S, S)` jitted, median over runs, in
  GFLOP/s (2 S^3 flops per product), the reference for every "fraction of peak";
- one `meta_grad` line per step on one real synthetic window pair `D_i`, `D_{i+1}` (`images`
  `(B, N, H, W, 3)` in [0, 1], `K` `(B, 3, 3)`; stream state `initial_state(F, cfg, B)`):
    `forward`           `L(theta, D_i)`, the loss only;
    `train`             `grad L(theta, D_i)` (loss + grad, Eq. 2);
    `meta_first_order`  grad of Eq. 3 with the inner gradient stopped (pretraining's program);
    `meta_first_order_scan`  the same as a two-step scan (`scan=True`, online adaptation's);
    `meta_exact`        grad of Eq. 3 through the inner gradient (Hessian-vector products);
  with the compile time `compile_s` (and its parts `trace_s`, `lower_s`, `xla_compile_s`:
  Python tracing to a jaxpr, lowering to StableHLO, XLA's compile), the median step time over `--runs` runs after
  compile and one warm-up (`block_until_ready`), FLOPs, achieved GFLOP/s and fraction of peak,
  and memory (below);
- `bwd`: `train` minus `forward` (time and FLOPs), the backward pass; the issue's target is a
  backward throughput of at least 30% of the measured FMA peak;
- `meta_grad_fidelity`: cosine similarity and relative norm difference `|g_exact - g_fo| / |g_exact|`
  between the first-order and exact meta-gradients, flattened over all parameters (and per
  sub-network), random init or `--ckpt` as the line states;
- `meta_grad_summary`: exact / first-order ratios of time, compile time, FLOPs and memory.

FLOPs: `gflops_xla` is XLA's cost analysis of the compiled program (all ops; a while loop's
body, e.g. the ConvLSTM scan, is counted once whatever its trip count); `gflops_fma` counts only
convolutions and matmuls (2 x multiply-adds; a transposed convolution's taps on inserted zeros
excluded) in the traced program, scan bodies times their length, remat recomputation included.
`gflops_fma` / `peak_frac_fma` are the ones to compare with an FMA peak. Precision is the
default one for both the model and the peak (on GPUs that allows TF32 for f32).

Kernels: `kernels` counts the compiled program's top-level fusions, convolutions and dots
(`kernel_count`), what XLA:CPU generates code for one by one.

Memory: `xla_temp_mb` / `xla_args_mb` / `xla_out_mb` are XLA's buffer assignment of the compiled
step (exact and deterministic, CPU and GPU). On CPU, `rss_peak_mb` is the peak resident set while
the timed runs execute (VmHWM reset through /proc/self/clear_refs after compile and malloc_trim;
a 1 ms sampler where that is not allowed) and `rss_delta_mb` that peak minus the resident set
before the runs; `compile_rss_delta_mb` the same for compiling. On GPU, `device_peak_mb` is
`memory_stats()['peak_bytes_in_use']`, a process-wide peak: use `--isolate` (one fresh process
per step) to make it per step; `--isolate` also keeps earlier steps' freed memory out of the
CPU numbers.

    python benchmarks/meta_grad.py --config cpu --isolate --out benchmarks/results.jsonl   # 64x208, N = 3
    python benchmarks/meta_grad.py --config paper --isolate --out benchmarks/results.jsonl # 128x416, N = 9
    python benchmarks/meta_grad.py --config tiny --runs 3      # smoke run (minutes on a busy CPU)
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from jaxvo import config
from jaxvo.meta import Task, initial_state, meta_value_and_grad, naive_value_and_grad, task_loss
from jaxvo.meta.online import feature_beta
from jaxvo.nets import model
from jaxvo.runtime import hwm_mb, machine, peak_rss_mb, rss_mb

STEPS = ("forward", "train", "meta_first_order", "meta_first_order_scan", "meta_exact")
BWD_TARGET = 0.30  # fraction of the FMA peak the backward pass should reach (issue 6)


# --- machine, output ---------------------------------------------------------------------------

def emit(row: dict, out: str | None) -> None:
    """Prints `row` as one JSON line and appends it to `out`."""
    line = json.dumps(row)
    print(line, flush=True)
    if out:
        with open(out, "a") as f:
            f.write(line + "\n")


def fresh_rows(script: str, option: str, names: str, choices: tuple, extra: list[str], runs: int,
               out: str | None) -> list[dict]:
    """Measures each of `names` (comma-separated, each one of `choices`, given as `option`) `runs`
    times, alternating, as `python script --one NAME *extra` in a fresh process with nothing
    cached (`JAXVO_XLA_CACHE=off`); each child's last stdout line is its JSON row, emitted with
    the machine and versions."""
    rows = []
    for _ in range(runs):
        for name in [s.strip() for s in names.split(",") if s.strip()]:
            if name not in choices:
                raise SystemExit(f"{Path(script).stem}: {option}: unknown {name!r} (expected {', '.join(choices)})")
            done = subprocess.run([sys.executable, script, "--one", name, *extra], capture_output=True, text=True,
                                  check=True, env={**os.environ, "JAXVO_XLA_CACHE": "off"})
            row = {**json.loads(done.stdout.strip().splitlines()[-1]), **machine()}
            emit(row, out)
            rows.append(row)
    return rows


# --- memory ------------------------------------------------------------------------------------

def trim() -> None:
    """Returns freed heap to the OS (glibc), so a later peak counts pages the step really touches."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


class PeakRSS:
    """Peak resident set inside a `with` block: VmHWM after a reset, else a 1 ms sampler."""

    def __enter__(self):
        self.base = rss_mb()
        try:
            with open("/proc/self/clear_refs", "w") as f:
                f.write("5")  # resets VmHWM to the current RSS (Linux >= 4.0)
            self.exact, self._stop = True, None
        except OSError:
            self.exact, self._stop, self._samples = False, threading.Event(), [self.base]
            self._thread = threading.Thread(target=self._sample, daemon=True)
            self._thread.start()
        return self

    def _sample(self):
        while not self._stop.wait(0.001):
            self._samples.append(rss_mb())

    def __exit__(self, *exc):
        if self.exact:
            self.peak = hwm_mb()
        else:
            self._stop.set()
            self._thread.join()
            self.peak = max(self._samples + [rss_mb()])
        self.delta = self.peak - self.base
        return False


def _device_mb(key: str) -> float | None:
    """`memory_stats()[key]` of the first device in MiB (None on CPU)."""
    stats = jax.devices()[0].memory_stats()
    return stats[key] / 2**20 if stats and key in stats else None


# --- FLOPs -------------------------------------------------------------------------------------

def xla_flops(compiled) -> float:
    """FLOPs of a compiled program from XLA's cost analysis (a dict, or a list of dicts)."""
    ca = compiled.cost_analysis()
    ca = [ca] if isinstance(ca, dict) else list(ca or [])
    return float(sum(c.get("flops", 0.0) for c in ca))


def fma_flops(jaxpr) -> float:
    """2 x multiply-adds of every convolution and matmul in a jaxpr; scan bodies times `length`."""
    from jax.extend.core import jaxprs_in_params

    total = 0.0
    for eqn in jaxpr.eqns:
        name = eqn.primitive.name
        if name == "dot_general":
            (contract, _), _ = eqn.params["dimension_numbers"]
            k = math.prod(eqn.invars[0].aval.shape[i] for i in contract)
            total += 2.0 * k * math.prod(eqn.outvars[0].aval.shape)
        elif name == "conv_general_dilated":
            rhs, spec = eqn.invars[1].aval.shape, eqn.params["dimension_numbers"].rhs_spec
            per_out = rhs[spec[1]] * math.prod(rhs[i] for i in spec[2:])  # in-features x kernel taps
            per_out /= math.prod(eqn.params["lhs_dilation"])  # a transposed conv's taps on inserted zeros are no work
            total += 2.0 * per_out * math.prod(eqn.outvars[0].aval.shape)
        subs = [fma_flops(j) for j in jaxprs_in_params(eqn.params)]
        if name == "cond":
            total += max(subs, default=0.0)
        else:
            total += (eqn.params["length"] if name == "scan" else 1) * sum(subs)
    return total


# --- the measured functions --------------------------------------------------------------------

def fma_peak(size: int, runs: int) -> dict:
    """Median f32 `(size, size) @ (size, size)` throughput (GFLOP/s) at default precision."""
    ka, kb = jax.random.split(jax.random.PRNGKey(0))
    a, b = jax.random.normal(ka, (size, size)), jax.random.normal(kb, (size, size))
    mm = jax.jit(jnp.matmul).lower(a, b).compile()
    jax.block_until_ready(mm(a, b))
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        jax.block_until_ready(mm(a, b))
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    return {"bench": "fma_peak", "op": f"f32 matmul {size}x{size} @ {size}x{size}", "runs": runs,
            "precision": str(jax.config.jax_default_matmul_precision or "default"),
            "median_s": round(med, 6), "gflop_s": round(2.0 * size**3 / med / 1e9, 2)}


def setup(args) -> tuple:
    """`(cfg, graphdef, params, source_stats, init)` from `--config` / `--ckpt` and shape flags."""
    if args.ckpt:
        from jaxvo import model_io

        pre = model_io.load(args.ckpt)
        cfg, graphdef, params, stats = pre.cfg, pre.graphdef, pre.params, pre.source_stats
        init = f"checkpoint {args.ckpt} step {pre.step}"
    else:
        cfg = config.load_config(args.config)
    shape = {k: v for k, v in (("height", args.height), ("width", args.width), ("window_len", args.window)) if v}
    cfg = config.override(dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, **shape)), args.set)
    if args.ckpt and args.set:  # an override may change the structure (e.g. the scan's unroll), not the params
        graphdef = model_io.abstract(cfg)[0]
    if not args.ckpt:
        graphdef, params, stats = model.init(jax.random.PRNGKey(args.seed), cfg.model)
        init = f"random init (seed {args.seed})"
    return cfg, graphdef, params, stats, init


def window_pair(cfg, batch: int, cache: str | None) -> tuple[dict, dict, str]:
    """`(D_i, D_{i+1})`, one frame apart, from synthetic `town_sunny` sequence 00 (real renders)."""
    from jaxvo.data import load_window, open_sequence, stack
    from jaxvo.data.synth import ensure_dataset

    m = cfg.model
    size = (m.height, m.width)
    root = ensure_dataset("town_sunny", seqs=["00"], frames=m.window_len + 1 + batch, size=size, seed=0, root=cache)
    seq = open_sequence("00", data_root=root)
    w = stack([load_window(seq, b + np.arange(m.window_len + 1), size) for b in range(batch)])
    d_i = {"images": jnp.asarray(w["images"][:, :-1]), "K": jnp.asarray(w["K"])}
    d_next = {"images": jnp.asarray(w["images"][:, 1:]), "K": jnp.asarray(w["K"])}
    return d_i, d_next, f"town_sunny seq 00 seed 0, frames 0..{m.window_len + batch - 1} at {m.height}x{m.width}"


def step_functions(cfg, graphdef) -> dict:
    """The measured steps, each `f(params, state, d_i, d_next)`."""
    task = Task.bind(graphdef, cfg, beta=feature_beta(cfg), carry_index=0)
    meta = lambda fo, scan=False: lambda p, s, d, dn: meta_value_and_grad(  # noqa: E731
        p, s, d, dn, task, alpha=cfg.meta.inner_lr, first_order=fo, scan=scan)[1]
    return {
        "forward": lambda p, s, d, dn: task_loss(p, s, d, task)[0],
        "train": lambda p, s, d, dn: naive_value_and_grad(p, s, d, task)[1],
        "meta_first_order": meta(True),
        "meta_first_order_scan": meta(True, scan=True),
        "meta_exact": meta(False),
    }


def kernel_count(compiled) -> dict | None:
    """Top-level kernels of a compiled program: the fusions, convolutions and dots of its
    unfused computations (entry, loop bodies and conditions), from the optimised HLO text;
    None where the backend gives no text. On XLA:CPU a lone op is a fusion too (`wrapped_*`)."""
    try:
        text = compiled.as_text()
    except Exception:  # noqa: BLE001  (not every backend prints its module)
        return None
    counts = {"fusion": 0, "convolution": 0, "dot": 0}
    for comp in re.split(r"\n(?=\S)", text):
        head = comp.split("\n", 1)[0].split("(")[0]
        if "fused" in head:  # the body of a fusion, not a kernel of its own
            continue
        for m in re.finditer(r"=\s*\S+\s+(fusion|convolution|dot)\(", comp):
            counts[m.group(1)] += 1
    return counts


def measure(name: str, fn, inputs: tuple, runs: int, options: dict | None = None) -> tuple[dict, object]:
    """Compiles (with XLA compiler `options`, if any) and times one step -> (row, the last result)."""
    trim()
    with PeakRSS() as compile_mem:
        t0 = time.perf_counter()
        traced = jax.jit(fn, compiler_options=options or None).trace(*inputs)
        t1 = time.perf_counter()
        lowered = traced.lower()
        t2 = time.perf_counter()
        compiled = lowered.compile()
        t3 = time.perf_counter()
        compile_s, split = t3 - t0, (t1 - t0, t2 - t1, t3 - t2)
        del lowered
    flops = xla_flops(compiled)
    kernels = kernel_count(compiled)
    fma = fma_flops(traced.jaxpr.jaxpr)
    del traced
    mem = compiled.memory_analysis()
    t0 = time.perf_counter()
    out = jax.block_until_ready(compiled(*inputs))  # warm-up: first-run allocations excluded
    first_s = time.perf_counter() - t0
    del out
    trim()
    dev_before = _device_mb("bytes_in_use")
    times = []
    with PeakRSS() as run_mem:
        for _ in range(runs):
            t0 = time.perf_counter()
            out = jax.block_until_ready(compiled(*inputs))
            times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    row = {
        "bench": "meta_grad", "step": name, "compile_s": round(compile_s, 3),
        **dict(zip(("trace_s", "lower_s", "xla_compile_s"), (round(x, 3) for x in split))), "first_run_s": round(first_s, 4),
        "median_s": round(med, 5), "min_s": round(min(times), 5), "max_s": round(max(times), 5), "runs": runs,
        "gflops_xla": round(flops / 1e9, 4), "gflops_fma": round(fma / 1e9, 4), "kernels": kernels,
        "gflop_s_xla": round(flops / med / 1e9, 3), "gflop_s_fma": round(fma / med / 1e9, 3),
        "xla_temp_mb": round(mem.temp_size_in_bytes / 2**20, 2), "xla_args_mb": round(mem.argument_size_in_bytes / 2**20, 2),
        "xla_out_mb": round(mem.output_size_in_bytes / 2**20, 2),
        "rss_before_mb": round(run_mem.base, 1), "rss_peak_mb": round(run_mem.peak, 1), "rss_delta_mb": round(run_mem.delta, 1),
        "compile_rss_peak_mb": round(compile_mem.peak, 1), "compile_rss_delta_mb": round(compile_mem.delta, 1),
        "rss_exact": run_mem.exact, "loadavg_1m_after_runs": round(os.getloadavg()[0], 2), "process_max_rss_mb": round(peak_rss_mb(), 1),
    }
    if dev_before is not None:
        row.update(device_in_use_mb=round(dev_before, 1), device_peak_mb=round(_device_mb("peak_bytes_in_use"), 1))
    return row, out


def flat_by_net(grads) -> dict[str, np.ndarray]:
    """float64 vectors of a gradient tree, one per top-level sub-network."""
    return {k: np.concatenate([np.ravel(np.asarray(x, np.float64)) for x in jax.tree.leaves(v)]) for k, v in grads.items()}


def fidelity(fo: dict, ex: dict) -> dict:
    """Cosine and relative norm difference of first-order vs exact meta-gradients (per net + all)."""
    def compare(a, b):  # None where a gradient is zero (e.g. MaskNet with loss.use_mask=False)
        na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
        return {"cosine": float(a @ b / (na * nb)) if na * nb > 0 else None,
                "rel_norm_diff": float(np.linalg.norm(b - a) / nb) if nb > 0 else None,
                "norm_first_order": na, "norm_exact": nb}

    keys = sorted(fo)
    per_net = {}
    for k in keys:
        c = compare(fo[k], ex[k])
        per_net[k] = {key: None if c[key] is None else round(c[key], 6) for key in ("cosine", "rel_norm_diff")}
    everything = compare(np.concatenate([fo[k] for k in keys]), np.concatenate([ex[k] for k in keys]))
    return {**everything, "per_net": per_net}


# --- driver ------------------------------------------------------------------------------------

def parse(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0], epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default="cpu", help="preset (tiny, cpu, paper) or configs/NAME.py (default cpu)")
    p.add_argument("--ckpt", default=None, metavar="RUN_DIR", help="pretrained params from a `jaxvo pretrain` run (its config; replaces --config)")
    p.add_argument("--height", type=int, default=None, help="override model.height (px)")
    p.add_argument("--width", type=int, default=None, help="override model.width (px)")
    p.add_argument("--window", type=int, default=None, help="override model.window_len N (frames)")
    p.add_argument("--batch", type=int, default=1, help="windows per step B (default 1)")
    p.add_argument("--runs", type=int, default=5, help="timed runs per step after compile and one warm-up (default 5)")
    p.add_argument("--steps", default=",".join(STEPS), help=f"comma-separated subset of {','.join(STEPS)}")
    p.add_argument("--isolate", action="store_true", help="measure each step in a fresh process (per-step peak memory)")
    p.add_argument("--peak-size", type=int, default=None, help="matmul size S of the FMA peak (default 2048 on CPU, 8192 on GPU)")
    p.add_argument("--seed", type=int, default=0, help="random-init seed")
    p.add_argument("--cache", default=None, metavar="DIR", help="synthetic data cache (default $JAXVO_CACHE or ~/.cache/jaxvo/synth)")
    p.add_argument("--out", default=None, metavar="FILE", help="also append the JSON lines to FILE")
    p.add_argument("--xla-option", action="append", default=[], metavar="KEY=VALUE",
                   help="an XLA compiler option for every measured program, e.g. xla_cpu_use_fusion_emitters=false "
                        "(jax.jit's compiler_options; repeatable)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="a config override, e.g. model.lstm_unroll=True (repeatable)")
    p.add_argument("--child", default=None, help=argparse.SUPPRESS)  # --isolate: directory for this step's result
    args = p.parse_args(argv)
    try:
        args.xla_options = dict(_option(o) for o in args.xla_option)
    except ValueError as e:
        p.error(f"--xla-option: {e}")
    bad = set(args.steps.split(",")) - set(STEPS)
    if bad:
        p.error(f"--steps: unknown {', '.join(sorted(bad))}; expected a subset of {','.join(STEPS)}")
    return args


def _option(text: str) -> tuple[str, object]:
    """`KEY=VALUE` -> (key, value as a bool, an int or the string)."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise ValueError(f"{text!r} is not KEY=VALUE")
    low = value.lower()
    if low in ("true", "false"):
        return key, low == "true"
    try:
        return key, int(value)
    except ValueError:
        return key, value


def run_steps(args, names) -> tuple[list[dict], dict, dict]:
    """Measures `names` in this process -> (rows, gradients of the meta steps, shared fields)."""
    cfg, graphdef, params, stats, init = setup(args)
    d_i, d_next, data = window_pair(cfg, args.batch, args.cache)
    state = initial_state(stats, cfg, args.batch)
    fns = step_functions(cfg, graphdef)
    m = cfg.model
    shared = {"config": cfg.name, "batch": args.batch, "height": m.height, "width": m.width, "window_len": m.window_len,
              "params": model.num_params(params), "init": init, "data": data, "beta": feature_beta(cfg),
              "inner_lr": cfg.meta.inner_lr, "isolated": bool(args.child), "xla_options": args.xla_options,
              "overrides": list(args.set)}
    rows, grads = [], {}
    for name in names:
        row, out = measure(name, fns[name], (params, state, d_i, d_next), args.runs, args.xla_options)
        rows.append(row)
        if name.startswith("meta"):
            grads[name] = flat_by_net(out)
        del out
    return rows, grads, shared


def run_isolated(args, names) -> tuple[list[dict], dict, dict]:
    """Runs each step in a fresh `python meta_grad.py --child DIR` process."""
    flags = [f"--{k}={v}" for k, v in (("config", args.config), ("ckpt", args.ckpt), ("height", args.height),
                                        ("width", args.width), ("window", args.window), ("batch", args.batch),
                                        ("runs", args.runs), ("seed", args.seed), ("cache", args.cache)) if v is not None]
    flags += [f"--xla-option={o}" for o in args.xla_option] + [f"--set={o}" for o in args.set]
    rows, grads, shared = [], {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            d = Path(tmp) / name
            d.mkdir()
            rc = subprocess.run([sys.executable, os.path.abspath(__file__), *flags, f"--steps={name}", f"--child={d}"]).returncode
            if rc != 0:  # e.g. killed for memory: report it and go on with the other steps
                rows.append({"bench": "meta_grad", "step": name, "error": f"child process exited with {rc}"})
                continue
            res = json.loads((d / "rows.json").read_text())
            rows += res["rows"]
            shared = res["shared"]
            if name.startswith("meta"):
                with np.load(d / f"{name}.npz") as z:
                    grads[name] = {k: z[k] for k in z.files}
    return rows, grads, shared


def main(argv=None) -> None:
    args = parse(argv)
    names = args.steps.split(",")
    if args.child:
        rows, grads, shared = run_steps(args, names)
        Path(args.child, "rows.json").write_text(json.dumps({"rows": rows, "shared": shared}))
        for name, g in grads.items():
            np.savez(Path(args.child, f"{name}.npz"), **g)
        return
    size = args.peak_size or (2048 if jax.devices()[0].platform == "cpu" else 8192)
    peak = fma_peak(size, max(args.runs, 5))
    emit({**peak, **machine()}, args.out)
    if args.isolate:
        window_pair(setup(args)[0], args.batch, args.cache)  # render the data once, before the children
        rows, grads, shared = run_isolated(args, names)
    else:
        rows, grads, shared = run_steps(args, names)
    shared = {**shared, "isolated": args.isolate}
    frac = lambda gflop_s: round(gflop_s / peak["gflop_s"], 4)
    by = {}
    for row in rows:
        if "error" not in row:
            row.update(peak_frac_xla=frac(row["gflop_s_xla"]), peak_frac_fma=frac(row["gflop_s_fma"]))
            by[row["step"]] = row
        emit({**row, **shared, **machine()}, args.out)
    if "forward" in by and "train" in by:
        f, t = by["forward"], by["train"]
        dt = t["median_s"] - f["median_s"]
        gx, gf = t["gflops_xla"] - f["gflops_xla"], t["gflops_fma"] - f["gflops_fma"]
        bwd = {"bench": "meta_grad", "step": "bwd", "of": "train - forward", "median_s": round(dt, 5),
               "gflops_xla": round(gx, 4), "gflops_fma": round(gf, 4),
               "gflop_s_xla": round(gx / dt, 3) if dt > 0 else None, "gflop_s_fma": round(gf / dt, 3) if dt > 0 else None}
        bwd.update(peak_frac_xla=frac(bwd["gflop_s_xla"]) if dt > 0 else None,
                   peak_frac_fma=frac(bwd["gflop_s_fma"]) if dt > 0 else None, target_peak_frac=BWD_TARGET,
                   meets_target=bool(dt > 0 and bwd["gflop_s_fma"] / peak["gflop_s"] >= BWD_TARGET))
        by["bwd"] = bwd
        emit({**bwd, **shared, **machine()}, args.out)
    if {"meta_first_order", "meta_exact"} <= grads.keys():
        emit({"bench": "meta_grad_fidelity", **fidelity(grads["meta_first_order"], grads["meta_exact"]), **shared, **machine()}, args.out)
    if {"meta_first_order", "meta_exact"} <= by.keys():
        fo, ex = by["meta_first_order"], by["meta_exact"]
        keys = ("median_s", "compile_s", "gflops_xla", "gflops_fma", "xla_temp_mb", "rss_delta_mb", "rss_peak_mb",
                "compile_rss_delta_mb", "device_peak_mb")
        ratio = {k: round(ex[k] / fo[k], 3) for k in keys if k in fo and fo[k]}
        summary = {"bench": "meta_grad_summary", "exact_over_first_order": ratio, "fma_peak_gflop_s": peak["gflop_s"]}
        if "bwd" in by:
            summary.update(bwd_peak_frac_fma=by["bwd"]["peak_frac_fma"], bwd_meets_target=by["bwd"]["meets_target"])
        emit({**summary, **shared, **machine()}, args.out)


if __name__ == "__main__":
    main()
