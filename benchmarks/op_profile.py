"""Benchmark: the compiled step's HLO ops by time, from the JAX profiler (which op limits the step).

Compiles one step of `meta_grad.py` (`forward`, `train`, `meta_first_order`, `meta_exact`, ...)
on one real window pair, runs it `--runs` times under `jax.profiler.trace` and reads the trace
back (`jax.profiler.ProfileData`): XLA:CPU records one event per executed thunk, carrying the
HLO instruction it ran (`hlo_op`). Each instruction of the optimised HLO (`compiled.as_text()`)
is put in one class:

    conv fwd              a convolution of the forward pass (or of a JVP's tangent)
    conv dgrad            input gradient of a stride-1 convolution (`transpose(...)` in its op name)
    conv dgrad strided    input gradient of a strided convolution (`lhs_dilate`: zeros inserted)
    conv wgrad            weight gradient (the window spans the activations, the output is kernel-sized)
    dot                   matmuls
    copy/transpose        layout copies and transposes (fusions named so, `copy`, `transpose`)
    reduce                reductions (outside convolutions; also those XLA emits as a dot with ones)
    elementwise           the remaining fusions and ops

A convolution keeps its class whether XLA hands it to YNNPACK (`ynn_fusion`, `kind=kCustom`) or
emits it itself. Control-flow thunks (`while`, `call`, `conditional`) contain their bodies'
events and are left out of the sums. Times are thunk time summed over XLA's threads (CPU time,
not wall time; with two threads the sum can exceed the step). For each class: the time per step,
its share, GFLOP per step (2 x multiply-adds from the HLO shapes; a base-dilated convolution's
taps on inserted zeros excluded) and the achieved GFLOP/s; then the slowest instructions.

Prints JSON lines: `op_profile_class` per class, `op_profile_op` per listed instruction (the
`--top` slowest) and one `op_profile` summary (step median wall time, thunk time, the class that
takes the most time, and the FMA peak as `meta_grad.py` measures it).

    python benchmarks/op_profile.py --config cpu --step train --runs 5
    python benchmarks/op_profile.py --config configs/mini_batch8_wide_jitter.py --step meta_exact
"""

from __future__ import annotations

import argparse
import collections
import glob
import math
import os
import re
import statistics
import sys
import tempfile
import time

import jax

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import meta_grad  # noqa: E402  (this folder's benchmark: setup, window pair, steps, peak)

from jaxvo.meta import initial_state  # noqa: E402
from jaxvo.meta.online import feature_beta  # noqa: E402
from jaxvo.runtime import machine  # noqa: E402

CLASSES = ("conv fwd", "conv dgrad", "conv dgrad strided", "conv wgrad", "dot", "copy/transpose", "reduce", "elementwise")
CONTROL = ("while", "call", "conditional")

_INSTR = re.compile(r"^\s*(?:ROOT\s+)?%(?P<name>[\w.\-]+)\s*=\s*(?P<shape>.+?)\s+(?P<op>[\w\-]+)\((?P<args>.*)$")
_COMP = re.compile(r"^(?:ENTRY\s+)?%(?P<name>[\w.\-]+)\s.*\{\s*$")
_ARRAY = re.compile(r"\w+\[([\d,]*)\]")


def _dims(shape: str) -> list[int]:
    """The dims of the first array in an HLO shape text (`f32[1,32,96,16]{3,2,1,0}` -> [1, 32, 96, 16])."""
    m = _ARRAY.search(shape)
    return [int(d) for d in m.group(1).split(",") if d] if m else []


def _window(rest: str, key: str, rank: int) -> list[int]:
    """A convolution's `window={... key=AxB ...}` entry as ints (`[1] * rank` where absent)."""
    m = re.search(rf"\b{key}=([\dx]+)", rest)
    return [int(v) for v in m.group(1).split("x")] if m else [1] * rank


def conv_info(line: str, operand_dims: list[list[int]]) -> tuple[str, float]:
    """One HLO convolution line -> (class, FLOPs): 2 x output elements x in-features x taps."""
    m = _INSTR.match(line)
    out = _dims(m.group("shape"))
    labels = re.search(r"dim_labels=(\w+)_(\w+)->(\w+)", line)
    rhs_labels = labels.group(2)
    rhs = operand_dims[1] if len(operand_dims) > 1 else []
    rank = len(out) - 2
    size = _window(line, "size", rank)
    lhs_dilate = _window(line, "lhs_dilate", rank)
    in_features = rhs[rhs_labels.index("i")] if rhs else 1  # per feature group already, in HLO's kernel shape
    flops = 2.0 * math.prod(out) * in_features * math.prod(size) / math.prod(lhs_dilate)
    out_spatial = [out[labels.group(3).index(str(d))] for d in range(rank)]
    if math.prod(size) > math.prod(out_spatial):  # the window spans the activations: a weight gradient
        cls = "conv wgrad"
    elif math.prod(lhs_dilate) > 1:
        cls = "conv dgrad strided"
    elif "transpose(" in line:
        cls = "conv dgrad"
    else:
        cls = "conv fwd"
    return cls, flops


def hlo_classes(text: str) -> dict[str, dict]:
    """Optimised HLO text -> {instruction name: {'cls', 'flops', 'op', 'shape', 'meta'}}."""
    comps: dict[str, list[str]] = {}
    current = None
    for line in text.splitlines():
        c = _COMP.match(line)
        if c:
            current = comps.setdefault(c.group("name"), [])
            continue
        if current is not None and _INSTR.match(line):
            current.append(line)
    shapes = {}  # instruction name -> dims, across computations (names are unique in a module)
    for lines in comps.values():
        for line in lines:
            m = _INSTR.match(line)
            shapes[m.group("name")] = _dims(m.group("shape"))

    def operand_dims(m) -> list[list[int]]:
        return [shapes.get(a, []) for a in re.findall(r"%([\w.\-]+)", m.group("args"))]

    def convs_in(comp: str, seen=()) -> list[tuple[str, float]]:
        found = []
        for line in comps.get(comp, []):
            m = _INSTR.match(line)
            if m.group("op") == "convolution":
                found.append(conv_info(line, operand_dims(m)))
            for sub in re.findall(r"calls=%([\w.\-]+)", line):
                if sub not in seen:
                    found += convs_in(sub, seen + (comp,))
        return found

    def dots_in(comp: str) -> float:
        return sum(dots_in_line(line, shapes) for line in comps.get(comp, []) if _INSTR.match(line).group("op") == "dot")

    info = {}
    for lines in comps.values():
        for line in lines:
            m = _INSTR.match(line)
            name, op = m.group("name"), m.group("op")
            meta = re.search(r'op_name="([^"]*)"', line)
            meta = meta.group(1) if meta else ""
            flops, cls = 0.0, None
            if op in CONTROL:
                cls = "control"
            elif op == "convolution":
                cls, flops = conv_info(line, operand_dims(m))
            elif op == "fusion":
                called = re.findall(r"calls=%([\w.\-]+)", line)
                convs = [c for sub in called for c in convs_in(sub)]
                dflops = sum(dots_in(sub) for sub in called)
                if convs:
                    cls, flops = convs[0][0], sum(f for _, f in convs) + dflops
                elif dflops and meta.endswith("reduce_sum"):
                    cls, flops = "reduce", dflops  # a reduction XLA emits as a dot with ones
                elif dflops:
                    cls, flops = "dot", dflops
                elif "copy" in name or "transpose" in name:
                    cls = "copy/transpose"
                elif "reduce" in name:
                    cls = "reduce"
            elif op == "dot":
                cls, flops = "dot", dots_in_line(line, shapes)
            elif op in ("copy", "transpose"):
                cls = "copy/transpose"
            elif op in ("reduce", "reduce-window"):
                cls = "reduce"
            info[name] = {"cls": cls or "elementwise", "flops": flops, "op": op, "shape": m.group("shape").split(" ")[0],
                          "meta": meta}
    return info


def dots_in_line(line: str, shapes: dict) -> float:
    """One HLO dot line -> FLOPs: 2 x output elements x the contracted size of its lhs."""
    m = _INSTR.match(line)
    args = re.findall(r"%([\w.\-]+)", m.group("args"))
    lhs = shapes.get(args[0], [])
    cd = re.search(r"lhs_contracting_dims=\{([\d,]*)\}", line)
    k = math.prod(lhs[int(i)] for i in cd.group(1).split(",") if i) if cd and lhs else 1
    return 2.0 * k * math.prod(_dims(m.group("shape")))


def thunk_times(trace_dir: str, module_prefix: str) -> dict[str, list[float]]:
    """{hlo_op: [durations in s]} of the thunks of modules whose name starts with `module_prefix`."""
    (path,) = glob.glob(os.path.join(trace_dir, "**", "*.xplane.pb"), recursive=True)
    out: dict[str, list[float]] = collections.defaultdict(list)
    for plane in jax.profiler.ProfileData.from_file(path).planes:
        for line in plane.lines:
            for ev in line.events:
                stats = dict(ev.stats)
                if "hlo_op" in stats and str(stats.get("hlo_module", "")).startswith(module_prefix):
                    out[str(stats["hlo_op"])].append(ev.duration_ns * 1e-9)
    return out


def profile(args) -> list[dict]:
    cfg, graphdef, params, stats, init = meta_grad.setup(args)
    fn = meta_grad.step_functions(cfg, graphdef)[args.step]
    d_i, d_next, data = meta_grad.window_pair(cfg, args.batch, args.cache)
    state = initial_state(stats, cfg, args.batch)
    inputs = (params, state, d_i, d_next)

    def step(*a):
        return fn(*a)

    step.__name__ = f"op_profile_{args.step}"
    compiled = jax.jit(step).lower(*inputs).compile()
    info = hlo_classes(compiled.as_text())
    jax.block_until_ready(compiled(*inputs))
    times = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        jax.block_until_ready(compiled(*inputs))
        times.append(time.perf_counter() - t0)
    with tempfile.TemporaryDirectory() as tmp:
        with jax.profiler.trace(tmp):
            for _ in range(args.runs):
                jax.block_until_ready(compiled(*inputs))
        events = thunk_times(tmp, f"jit_{step.__name__}")
    m = cfg.model
    shared = {"config": cfg.name, "step": args.step, "batch": args.batch, "height": m.height, "width": m.width,
              "window_len": m.window_len, "init": init, "data": data, "beta": feature_beta(cfg), "runs": args.runs, **machine()}
    per_class = collections.defaultdict(lambda: {"s": 0.0, "flops": 0.0, "ops": 0, "calls": 0})
    per_op = []
    unknown = 0.0
    for name, durs in events.items():
        i = info.get(name)
        if i is None:
            unknown += sum(durs)
            continue
        if i["cls"] == "control":
            continue
        s = sum(durs) / args.runs
        calls = len(durs) / args.runs
        c = per_class[i["cls"]]
        c["s"] += s
        c["flops"] += i["flops"] * calls
        c["ops"] += 1
        c["calls"] += calls
        per_op.append({"op": name, "class": i["cls"], "ms": s * 1e3, "calls": calls, "gflop": i["flops"] * calls / 1e9,
                       "shape": i["shape"], "op_name": i["meta"][-120:]})
    total = sum(c["s"] for c in per_class.values())
    rows = []
    for cls in CLASSES:
        c = per_class.get(cls)
        if not c:
            continue
        rows.append({"bench": "op_profile_class", **shared, "class": cls, "ms": round(c["s"] * 1e3, 3),
                     "share": round(c["s"] / total, 4), "gflop": round(c["flops"] / 1e9, 4),
                     "gflop_s": round(c["flops"] / c["s"] / 1e9, 2) if c["s"] and c["flops"] else None,
                     "instructions": c["ops"], "calls": round(c["calls"], 1)})
    per_op.sort(key=lambda r: -r["ms"])
    for r in per_op[: args.top]:
        rows.append({"bench": "op_profile_op", "config": cfg.name, "step": args.step, **r, "ms": round(r["ms"], 3),
                     "share": round(r["ms"] / 1e3 / total, 4), "gflop": round(r["gflop"], 4),
                     "gflop_s": round(r["gflop"] / r["ms"] * 1e3, 2) if r["gflop"] else None})
    peak = meta_grad.fma_peak(args.peak_size, 5)
    top = max(rows[: len(per_class)], key=lambda r: r["ms"])["class"] if per_class else None
    conv_flops = sum(per_class[c]["flops"] for c in CLASSES[:4] if c in per_class)
    conv_s = sum(per_class[c]["s"] for c in CLASSES[:4] if c in per_class)
    rows.append({"bench": "op_profile", **shared, "step_ms_median": round(statistics.median(times) * 1e3, 3),
                 "thunk_ms": round(total * 1e3, 3), "unmatched_ms": round(unknown / args.runs * 1e3, 3),
                 "instructions": len(per_op), "limiting_class": top,
                 "conv_gflop_s": round(conv_flops / conv_s / 1e9, 2) if conv_s else None,
                 "fma_peak_gflop_s": peak["gflop_s"],
                 "conv_peak_frac": round(conv_flops / conv_s / 1e9 / peak["gflop_s"], 4) if conv_s else None})
    return rows


def parse(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0], epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default="cpu", help="preset (tiny, cpu, paper) or configs/NAME.py (default cpu)")
    p.add_argument("--ckpt", default=None, metavar="RUN_DIR", help="pretrained params from a `jaxvo pretrain` run")
    p.add_argument("--height", type=int, default=None, help="override model.height (px)")
    p.add_argument("--width", type=int, default=None, help="override model.width (px)")
    p.add_argument("--window", type=int, default=None, help="override model.window_len N (frames)")
    p.add_argument("--batch", type=int, default=1, help="windows per step B (default 1)")
    p.add_argument("--step", default="train", choices=meta_grad.STEPS, help="the step to profile (default train)")
    p.add_argument("--runs", type=int, default=5, help="timed and profiled runs after one warm-up (default 5)")
    p.add_argument("--top", type=int, default=15, help="how many of the slowest instructions to list (default 15)")
    p.add_argument("--peak-size", type=int, default=2048, help="matmul size of the FMA peak (default 2048)")
    p.add_argument("--seed", type=int, default=0, help="random-init seed")
    p.add_argument("--cache", default=None, metavar="DIR", help="synthetic data cache")
    p.add_argument("--out", default=None, metavar="FILE", help="also append the JSON lines to FILE")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="a config override, e.g. model.lstm_unroll=False (repeatable)")
    return p.parse_args(argv)


def main(argv=None) -> list[dict]:
    args = parse(argv)
    rows = profile(args)
    for row in rows:
        meta_grad.emit(row, args.out)
    return rows


if __name__ == "__main__":
    main()
