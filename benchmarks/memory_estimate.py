"""Benchmark: the memory a step needs, from XLA's buffer assignment, without running it.

For each rematerialisation policy in `--remat` (`model.remat`: `none`, `encoders`) and each step
in `--steps` (the steps of `meta_grad.py`: `train`, `meta_first_order`, `meta_exact`, ...), lowers
and compiles the step for `--config` at `--batch` windows on abstract inputs
(`jax.ShapeDtypeStruct`: nothing is allocated or run, so the `paper` config can be sized on a
laptop) and reads the compiled program's `memory_analysis()`. One JSON line per (policy, step)
with the machine, versions and shapes:

- `temp_mb` (XLA's temporaries: activations kept for the backward, workspaces), `args_mb`
  (parameters, stream state, the two windows), `out_mb` (gradients), and `step_mb`, their sum;
- `train_state_mb`: parameters and Adam's two moments, which pretraining holds besides the step;
- `total_mb` = `step_mb` + `train_state_mb`, and `fits` for each budget of `--budgets-gb`
  (default 11, the paper's 1080 Ti, and 24): `total_mb` at most 90 % of the budget (the rest for
  the CUDA context, the allocator's fragmentation and the prefetched batch).

The buffer assignment is XLA's for the backend it runs on: on a CPU it sizes the program that a
GPU would run, but XLA:GPU fuses differently (a few percent either way in temporaries), so
rerun this on the GPU (`benchmarks/gpu_check.sh`) before relying on a margin of under 10 %.

    python benchmarks/memory_estimate.py --config paper --batch 4          # the paper's setting
    python benchmarks/memory_estimate.py --config cpu --steps train --remat none,encoders
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
from meta_grad import STEPS, emit, machine, step_functions  # noqa: E402

from jaxvo import config  # noqa: E402
from jaxvo.meta import initial_state  # noqa: E402
from jaxvo.modes import REMAT  # noqa: E402
from jaxvo.nets import model  # noqa: E402

MB = 2**20
HEADROOM = 0.9  # fraction of a device's memory a step may plan to use


def parse(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default="paper", help="preset or config file (default paper)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    p.add_argument("--batch", type=int, default=4, help="windows per step (default 4, the paper's)")
    p.add_argument("--steps", default="meta_first_order,meta_exact", help=f"subset of {','.join(STEPS)}")
    p.add_argument("--remat", default=",".join(REMAT), help=f"policies (default {','.join(REMAT)})")
    p.add_argument("--budgets-gb", default="11,24", help="device memory budgets in GB (default 11,24)")
    p.add_argument("--out", help="also append the JSON lines to this file")
    a = p.parse_args(argv)
    for flag, value, known in (("--steps", a.steps, STEPS), ("--remat", a.remat, REMAT)):
        bad = set(value.split(",")) - set(known)
        if bad:
            p.error(f"{flag}: unknown {', '.join(sorted(bad))}; expected a subset of {','.join(known)}")
    return a


def abstract_inputs(cfg, batch: int):
    """`(graphdef, params, state, d_i, d_next)`, the arrays as `ShapeDtypeStruct`s."""
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), cfg.model)
    spec = lambda t: jax.tree.map(lambda x: jax.ShapeDtypeStruct(jnp.shape(x), jnp.result_type(x)), t)  # noqa: E731
    m = cfg.model
    window = {"images": jax.ShapeDtypeStruct((batch, m.window_len, m.height, m.width, 3), jnp.float32),
              "K": jax.ShapeDtypeStruct((batch, 3, 3), jnp.float32)}
    return graphdef, spec(params), spec(initial_state(stats, cfg, batch)), window, dict(window)


def tree_mb(tree) -> float:
    return sum(x.size * jnp.dtype(x.dtype).itemsize for x in jax.tree.leaves(tree)) / MB


def main(argv=None) -> list[dict]:
    a = parse(argv)
    base = config.override(config.load_config(a.config), a.set)
    budgets = [float(b) for b in a.budgets_gb.split(",")]
    rows = []
    for remat in a.remat.split(","):
        cfg = dataclasses.replace(base, model=dataclasses.replace(base.model, remat=remat))
        graphdef, params, state, d_i, d_next = abstract_inputs(cfg, a.batch)
        fns = step_functions(cfg, graphdef)
        params_mb = tree_mb(params)
        for name in a.steps.split(","):
            t0 = time.perf_counter()
            mem = jax.jit(fns[name]).lower(params, state, d_i, d_next).compile().memory_analysis()
            compile_s = time.perf_counter() - t0
            temp, args, out = (x / MB for x in (mem.temp_size_in_bytes, mem.argument_size_in_bytes, mem.output_size_in_bytes))
            step_mb = temp + args + out
            total = step_mb + 3 * params_mb  # parameters and Adam's two moments
            m = cfg.model
            row = {"bench": "memory_estimate", **machine(), "config": cfg.name, "step": name, "remat": remat,
                   "batch": a.batch, "height": m.height, "width": m.width, "window_len": m.window_len,
                   "params": sum(math.prod(x.shape) for x in jax.tree.leaves(params)), "compile_s": round(compile_s, 2),
                   "temp_mb": round(temp, 3), "args_mb": round(args, 3), "out_mb": round(out, 3),
                   "step_mb": round(step_mb, 3), "train_state_mb": round(3 * params_mb, 3), "total_mb": round(total, 3),
                   "fits": {f"{b:g}GB": bool(total <= HEADROOM * b * 1e9 / MB) for b in budgets}}
            emit(row, a.out)
            rows.append(row)
    return rows


if __name__ == "__main__":
    main()
