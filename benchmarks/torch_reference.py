"""Benchmark: jaxvo against a PyTorch reference of the same network, loss and meta-steps.

The PyTorch model (`benchmarks/torch_ref/`) mirrors jaxvo layer for layer (DepthNet, PoseNet and
MaskNet with aligned LayerNorm, ConvLSTM over the window, repeat+crop upsampling, inverse warping
with bilinear sampling, the multi-scale SSIM + L1 + smoothness + mask loss), and is loaded with
jaxvo's own initial parameters. Both frameworks time the same four steps in one process, one
after the other per step: `forward` (task loss), `train` (loss gradient), `meta_first_order` and
`meta_exact` (Eq. 3; exact = grad of a function containing grad, i.e. second order). The torch
gradients are timed in two spellings, `torch.func` (`autodiff: func`, nested `torch.func.grad`
like jaxvo's nested `jax.grad`) and `torch.autograd.grad` (`autodiff: autograd`).

    python benchmarks/torch_reference.py --check --config tiny     # parity: params, loss, gradients
    python benchmarks/torch_reference.py --config cpu --runs 5      # timings, JSON lines
    python benchmarks/torch_reference.py --config paper --height 128 --width 416 --window 9

Timing: median of `--runs` runs after `--warmup` runs (for JAX the first warm-up call compiles;
`compile_s` is its time less one step). `median_cpu_s` is process CPU time per run (all threads),
steadier than wall time when other jobs share the cores. `peak_rss_mb` is the process's resident
set sampled every 2 ms during that (framework, step)'s warm-up and timed runs: it includes what
both frameworks keep resident from earlier steps (`rss_before_mb`); run `--frameworks torch` or
`--frameworks jax` with one `--steps` for an isolated figure. Threads: torch uses
`torch.get_num_threads()` (`--threads N` sets it; on a loaded machine its OpenMP pool at 2+
threads can stall badly, 1 thread is steadier), JAX the XLA:CPU pool (`--jax-threads 1` makes it
single-threaded). The last line holds the ratios torch / jax of wall and CPU medians.
Needs PyTorch: `pip install torch==2.13.0` (not a jaxvo dependency); without it the script says
so and exits 0.

What differs from jaxvo on purpose: tensors are NCHW (channels_last memory format by default,
~5-10% faster for the gradient steps on CPU) instead of NHWC; bilinear sampling is
`F.grid_sample(align_corners=True, padding_mode='zeros')` (the same function as jaxvo's
gather-based `bilinear_sample`); the image pyramid uses `F.interpolate(antialias=True)`, equal to
`jax.image.resize(..., 'linear')` to ~2e-7; LayerNorm's affine step is folded into one
`addcmul`; the exact meta-gradient is plain nested differentiation (jaxvo uses
reverse-over-forward Hessian-vector products in a custom VJP, the same derivative); the
first-order step evaluates the inner gradient at detached parameters (jaxvo stops the gradient
after computing it: the same value, without recording the inner backward for the outer one);
the batch-mean `observed` statistics that jaxvo returns as aux are not computed (unused by the
timed outputs, so XLA drops them from jaxvo's steps too).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import statistics
import sys
import threading
import time

STEPS = ("forward", "train", "meta_first_order", "meta_exact")


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


class _PeakRss:
    """Samples the process's RSS every `interval` s in a thread; `.peak` in MB."""

    def __init__(self, interval: float = 0.002):
        self.interval, self.peak, self._stop = interval, 0.0, threading.Event()

    def __enter__(self):
        self.before = self.peak = _rss_mb()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def _run(self):
        while not self._stop.is_set():
            self.peak = max(self.peak, _rss_mb())
            self._stop.wait(self.interval)

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, _rss_mb())


def _time(fn, sync, warmup: int, runs: int):
    """`(first_call_s, median_s, median_cpu_s, peak_rss_mb, rss_before_mb)` of `sync(fn())`.

    `median_cpu_s` is process CPU time (all threads) per run: less sensitive than wall time to
    other jobs sharing the cores.
    """
    with _PeakRss() as rss:
        t0 = time.perf_counter()
        sync(fn())
        first = time.perf_counter() - t0
        for _ in range(warmup - 1):
            sync(fn())
        times, cpu = [], []
        for _ in range(runs):
            t0, c0 = time.perf_counter(), time.process_time()
            sync(fn())
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    return first, statistics.median(times), statistics.median(cpu), rss.peak, rss.before


def port(tree, torch, memory_format=None) -> dict:
    """A jaxvo params-shaped tree (params or gradients) -> `{torch name: tensor}` in torch layout.

    Paths join with '.'; `kernel` becomes `weight`, conv kernels HWIO -> OIHW, dense (in, out) -> (out, in).
    """
    import jax
    import numpy as np

    out = {}
    for path, leaf in jax.tree_util.tree_flatten_with_path(tree)[0]:
        keys = [str(getattr(k, "key", k)) for k in path]
        a = np.asarray(leaf, dtype=np.float32)
        if keys[-1] == "kernel":
            keys[-1] = "weight"
            a = a.transpose(3, 2, 0, 1) if a.ndim == 4 else a.T
        t = torch.from_numpy(np.array(a))  # a writable copy
        if memory_format is not None and t.ndim == 4:
            t = t.contiguous(memory_format=memory_format)
        out[".".join(keys)] = t
    return out


def _to_torch_state(state, torch, memory_format):
    """jaxvo StreamState -> `(stats, carry)` of torch tensors (carry NHWC -> NCHW)."""
    import numpy as np

    stats = {k: tuple(torch.from_numpy(np.array(x, np.float32)) for x in v) for k, v in state.stats.items()}
    carry = {k: tuple(torch.from_numpy(np.array(x, np.float32)).permute(0, 3, 1, 2).contiguous(
        memory_format=memory_format) for x in v) for k, v in state.carry.items()}
    return stats, carry


def _to_torch_window(d, torch):
    import numpy as np

    return {"images": torch.from_numpy(np.array(d["images"], np.float32)).permute(0, 1, 4, 2, 3).contiguous(),
            "K": torch.from_numpy(np.array(d["K"], np.float32))}


def _build(args):
    """Config, jaxvo's (params, state, windows, jitted steps) and torch's counterparts."""
    import jax
    import jax.numpy as jnp
    import torch

    from jaxvo import config
    from jaxvo.meta import Task, initial_state, meta_value_and_grad, naive_value_and_grad, task_loss
    from jaxvo.nets import model
    from torch_ref.meta import make_steps
    from torch_ref.task import VONet

    cfg = config.load_config(args.config)
    sizes = {k: v for k, v in (("height", args.height), ("width", args.width), ("window_len", args.window)) if v}
    cfg = config.override(dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, **sizes)), args.set)
    # The PyTorch twin mirrors per-frame alignment, a carried ConvLSTM state and channel-mean
    # L1 (the settings it was written against); jaxvo runs the same maths for the comparison.
    cfg = config.override(cfg, ["meta.align=frame", "meta.lstm_state=stream", "loss.l1=mean"])
    m = cfg.model

    graphdef, params, stats = model.init(jax.random.PRNGKey(0), m)
    state = initial_state(stats, cfg, args.batch)

    def window(key):  # as benchmarks/meta_grad.py
        images = jax.random.uniform(key, (args.batch, m.window_len, m.height, m.width, 3))
        K = jnp.broadcast_to(jnp.array([[0.6 * m.width, 0, m.width / 2 - 0.5], [0, 0.6 * m.width, m.height / 2 - 0.5],
                                        [0, 0, 1.0]]), (args.batch, 3, 3))
        return {"images": images, "K": K}

    k1, k2 = jax.random.split(jax.random.PRNGKey(1))
    d_i, d_next = window(k1), window(k2)
    task = Task.bind(graphdef, cfg, beta=cfg.meta.beta, carry_index=0)
    alpha = cfg.meta.inner_lr
    jax_steps = {
        "forward": lambda: jax.jit(lambda p, s, d, _: task_loss(p, s, d, task)[0]),
        "train": lambda: jax.jit(lambda p, s, d, _: naive_value_and_grad(p, s, d, task)[1]),
        "meta_first_order": lambda: jax.jit(lambda p, s, d, dn: meta_value_and_grad(
            p, s, d, dn, task, alpha=alpha, first_order=True)[1]),
        "meta_exact": lambda: jax.jit(lambda p, s, d, dn: meta_value_and_grad(
            p, s, d, dn, task, alpha=alpha, first_order=False)[1]),
    }

    fmt = torch.channels_last if args.memory_format == "channels_last" else torch.contiguous_format
    net = VONet(cfg, beta=cfg.meta.beta, carry_index=0, memory_format=fmt)
    tparams = port(params, torch, fmt)
    expected = {k: tuple(p.shape) for k, p in net.named_parameters()}
    got = {k: tuple(p.shape) for k, p in tparams.items()}
    if expected != got:
        raise SystemExit(f"parameter layout differs: only torch {sorted(set(expected) - set(got))}, "
                         f"only jax {sorted(set(got) - set(expected))}, shapes "
                         f"{[k for k in expected if k in got and expected[k] != got[k]]}")
    jax_side = dict(params=params, state=state, d_i=d_i, d_next=d_next, steps=jax_steps,
                    num_params=model.num_params(params), task=task)
    torch_side = dict(net=net, params=tparams, state=_to_torch_state(state, torch, fmt),
                      d_i=_to_torch_window(d_i, torch), d_next=_to_torch_window(d_next, torch),
                      steps={a: make_steps(net, alpha, a) for a in args.autodiff.split(",")},
                      num_params=sum(p.numel() for p in net.parameters()))
    return cfg, jax_side, torch_side


def _cosine(a: dict, b: dict, torch) -> tuple[float, float, float, str]:
    """Cosine and relative error `|a - b| / |b|` over all entries; the worst per-tensor cosine."""
    va = torch.cat([a[k].reshape(-1).double() for k in sorted(b)])
    vb = torch.cat([b[k].reshape(-1).double() for k in sorted(b)])
    cos = float(va @ vb / (va.norm() * vb.norm()))
    rel = float((va - vb).norm() / vb.norm())
    worst, worst_k = 1.0, ""
    for k in b:
        x, y = a[k].reshape(-1).double(), b[k].reshape(-1).double()
        if y.norm() > 0:
            c = float(x @ y / (x.norm() * y.norm() + 1e-300))
            if c < worst:
                worst, worst_k = c, k
    return cos, rel, worst, worst_k


def check(args) -> int:
    """Parity of parameter count, task loss and the three gradients; prints one JSON line each."""
    import jax
    import torch

    cfg, jx, tc = _build(args)
    ok, grads = True, {}

    def emit(**rec):
        print(json.dumps({"bench": "torch_reference", "check": rec.pop("what"), "config": cfg.name, **rec}), flush=True)

    emit(what="params", jax=jx["num_params"], torch=tc["num_params"], ok=jx["num_params"] == tc["num_params"])
    ok &= jx["num_params"] == tc["num_params"]
    for name in args.steps.split(","):
        out_j = jax.block_until_ready(jx["steps"][name]()(jx["params"], jx["state"], jx["d_i"], jx["d_next"]))
        for autodiff, steps in tc["steps"].items():
            out_t = steps[name](tc["params"], tc["state"], tc["d_i"], tc["d_next"])
            if name == "forward":
                lj, lt = float(out_j), float(out_t)
                rel = abs(lt - lj) / abs(lj)
                emit(what="loss", autodiff=autodiff, jax=lj, torch=lt, rel_err=rel, ok=rel < 1e-4)
                ok &= rel < 1e-4
            else:
                grads[autodiff, name] = (out_t, port(out_j, torch))
                cos, rel, worst, worst_k = _cosine(*grads[autodiff, name], torch)
                emit(what=f"grad_{name}", autodiff=autodiff, cosine=cos, rel_err=rel, worst_tensor_cosine=worst,
                     worst_tensor=worst_k, ok=cos > 0.999)
                ok &= cos > 0.999
        del out_j
        jax.clear_caches()
    for autodiff in tc["steps"]:
        if (autodiff, "meta_exact") not in grads or (autodiff, "meta_first_order") not in grads:
            continue
        # With alpha = 1e-4 the exact and first-order gradients nearly coincide, so agreement of the
        # exact one alone says little about its second-order part: compare exact - first-order too
        # (the alpha H term and the gradient through the carried state).
        (et, ej), (ft, fj) = grads[autodiff, "meta_exact"], grads[autodiff, "meta_first_order"]
        dt, dj = {k: et[k] - ft[k] for k in ej}, {k: ej[k] - fj[k] for k in ej}
        cos, rel, worst, worst_k = _cosine(dt, dj, torch)
        norm = float(torch.cat([v.reshape(-1) for v in dj.values()]).norm()
                     / torch.cat([v.reshape(-1) for v in ej.values()]).norm())
        emit(what="grad_meta_exact_minus_first_order", autodiff=autodiff, cosine=cos, rel_err=rel,
             relative_size=norm, worst_tensor_cosine=worst, worst_tensor=worst_k, ok=cos > 0.99)
        ok &= cos > 0.99
    for name in args.steps.split(","):
        if ("func", name) in grads and ("autograd", name) in grads:
            f, g = grads["func", name][0], grads["autograd", name][0]
            emit(what=f"func_vs_autograd_{name}", max_abs_diff=max(float((f[k] - g[k]).abs().max()) for k in f))
    return 0 if ok else 1


def bench(args) -> None:
    import jax
    import torch

    import jaxvo
    from jaxvo.runtime import cpu_model

    cfg, jx, tc = _build(args)
    m = cfg.model
    frameworks = args.frameworks.split(",")
    common = {
        "bench": "torch_reference", "config": cfg.name, "batch": args.batch, "height": m.height, "width": m.width,
        "window_len": m.window_len, "machine": cpu_model(), "cpus": os.cpu_count(),
        "torch": torch.__version__, "jax": jax.__version__, "jaxvo": jaxvo.__version__,
        "threads": torch.get_num_threads(), "jax_threads": args.jax_threads or "default",
        "memory_format": args.memory_format, "overrides": list(args.set),
    }
    medians, cpu_medians = {}, {}
    for name in args.steps.split(","):
        runs = [("torch", a) for a in tc["steps"]] if "torch" in frameworks else []
        runs += [("jax", None)] if "jax" in frameworks else []
        for fw, autodiff in runs:
            if fw == "torch":
                steps = tc["steps"][autodiff]
                fn = lambda: steps[name](tc["params"], tc["state"], tc["d_i"], tc["d_next"])  # noqa: E731
                first, med, cpu, peak, before = _time(fn, lambda out: out, args.warmup, args.runs)
                extra = {"autodiff": autodiff, "params": tc["num_params"], "first_call_s": round(first, 3)}
            else:
                step = jx["steps"][name]()
                fn = lambda: step(jx["params"], jx["state"], jx["d_i"], jx["d_next"])  # noqa: E731
                first, med, cpu, peak, before = _time(fn, jax.block_until_ready, args.warmup, args.runs)
                extra = {"params": jx["num_params"], "compile_s": round(first - med, 3)}
                del step, fn
                jax.clear_caches()
            medians[(autodiff or fw, name)], cpu_medians[(autodiff or fw, name)] = med, cpu
            print(json.dumps({**common, "framework": fw, "step": name, **extra, "median_s": round(med, 5),
                              "median_cpu_s": round(cpu, 5),
                              "runs": args.runs, "warmup": args.warmup, "peak_rss_mb": round(peak, 1),
                              "rss_before_mb": round(before, 1),
                              "ru_maxrss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}),
                  flush=True)
    def ratios(table):
        return {a: {n: round(table[a, n] / table["jax", n], 3) for n in args.steps.split(",")
                    if (a, n) in table and ("jax", n) in table} for a in tc["steps"]}

    print(json.dumps({**common, "ratios_torch_over_jax": ratios(medians),
                      "cpu_time_ratios_torch_over_jax": ratios(cpu_medians)}), flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="cpu", help="jaxvo preset (paper, cpu, tiny) or configs/NAME.py")
    parser.add_argument("--height", type=int, help="px, overrides model.height")
    parser.add_argument("--width", type=int, help="px, overrides model.width")
    parser.add_argument("--window", type=int, help="frames N, overrides model.window_len")
    parser.add_argument("--batch", type=int, default=1)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--warmup", type=int, default=2, help="runs before timing (>= 1; JAX compiles in the first)")
    parser.add_argument("--steps", default=",".join(STEPS))
    parser.add_argument("--frameworks", default="torch,jax")
    parser.add_argument("--autodiff", default="func,autograd",
                        help="torch gradient spellings to run: torch.func (func) and/or torch.autograd.grad")
    parser.add_argument("--memory-format", default="channels_last", choices=("contiguous", "channels_last"))
    parser.add_argument("--threads", type=int, help="torch.set_num_threads (default: torch's choice)")
    parser.add_argument("--jax-threads", type=int, choices=(1,),
                        help="1: single-threaded XLA:CPU (XLA_FLAGS, set before JAX is imported)")
    parser.add_argument("--check", action="store_true", help="parity checks instead of timings")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                        help="a jaxvo config override, e.g. model.lstm_unroll=True (repeatable)")
    args = parser.parse_args()
    if args.jax_threads == 1:
        os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "")
                                   + " --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")
    try:
        import torch
    except ImportError:
        print("torch_reference: PyTorch is not installed; `pip install torch==2.13.0` (CPU build) to run "
              "this benchmark. It is not a jaxvo dependency.")
        return 0
    if args.threads:
        torch.set_num_threads(args.threads)
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # for torch_ref/
    if args.check:
        return check(args)
    bench(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
