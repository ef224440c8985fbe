"""Benchmark: what the pose refinement of `jaxvo adapt` costs to compile, by spelling.

At a stride below N - 1 the first window refines all N - 1 pairs and every later window only its
newest `stride`. Two spellings of that refinement (`adapt.refine_levels` levels of Gauss-Newton,
jaxvo/geometry/refine.py), jitted alone on the model's window:

- `scan` (the library's, `jaxvo.meta.online.refine_outputs(which=...)`): one `lax.scan` over the
  pairs whose body refines its pair or passes it (`lax.cond`): the refinement compiled once;
- `cond` (the spelling until the tenth session): a `lax.cond` on the first window between two
  vmapped refinements, all pairs and the newest `stride`: the refinement compiled twice.

Each spelling is measured in a fresh process (nothing from JAX's in-memory or persistent
caches): `trace_s` (Python to a jaxpr), `lower_s` (to StableHLO), `xla_compile_s`, and the
median call of the first and of a later window (`first_ms`, `later_ms`). One JSON line each,
with the machine and versions.

    python benchmarks/refine_compile.py --runs 2 --out benchmarks/results/refine-compile.jsonl
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

SPELLINGS = ("scan", "cond")


def _cond_spelling(window, out, a, first, stride):
    """The tenth session's predecessor: a `lax.cond` between two vmapped refinements."""
    import jax
    import jax.numpy as jnp

    from jaxvo.geometry.refine import refine_pose

    images, K = window["images"][0], window["K"][0]
    depth, T = out["depth"][..., None], out["T_prev_cur"]
    refine = functools.partial(refine_pose, levels=a.refine_levels, iters=a.refine_iters,
                               translation=(bool(a.refine_lateral), True, True), jacobian=a.refine_jacobian)

    def some(k):
        new = jax.vmap(refine, in_axes=(0, 0, 0, 0, None))(images[-k:], images[-k - 1:-1], depth[-k:], T[-k:], K)
        return jnp.concatenate([T[:-k], new])

    return jax.lax.cond(first, lambda: some(T.shape[0]), lambda: some(stride))


def measure(spelling: str, ckpt: str | None, config_path: str | None, calls: int) -> dict:
    """One spelling's row, in this process."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from jaxvo import config, model_io
    from jaxvo.meta.online import for_sequence, refine_outputs
    from jaxvo.run.demo import shipped_model

    if config_path:
        cfg = config.load_config(config_path)
    else:
        cfg = model_io.load(ckpt or shipped_model()).cfg
    cfg = for_sequence(cfg, "kitti")  # a driving sequence's refinement
    m, a = cfg.model, cfg.adapt
    stride = config.adapt_stride(cfg)
    p = m.window_len - 1
    if a.refine_levels == 0 or stride >= p:
        raise SystemExit(f"refine_compile: needs adapt.refine_levels > 0 and adapt.stride < N - 1 = {p} "
                         f"(has {a.refine_levels}, {stride})")
    rng = np.random.default_rng(0)
    window = {"images": jnp.asarray(rng.uniform(size=(1, m.window_len, m.height, m.width, 3)), jnp.float32),
              "K": jnp.asarray([[[0.58 * m.width, 0, m.width / 2], [0, 1.9 * m.height, m.height / 2], [0, 0, 1]]],
                               jnp.float32)}
    out = {"T_prev_cur": jnp.tile(jnp.eye(4), (p, 1, 1)).at[:, 2, 3].set(-0.05),
           "depth": jnp.asarray(rng.uniform(5.0, 20.0, size=(m.window_len, m.height, m.width)), jnp.float32)}

    def program(window, out, first):
        if spelling == "scan":
            return refine_outputs(window, out, a, which=first | (jnp.arange(p) >= p - stride))["T_prev_cur"]
        return _cond_spelling(window, out, a, first, stride)

    args = (window, out, jnp.bool_(True))
    t0 = time.perf_counter()
    traced = jax.jit(program).trace(*args)
    t1 = time.perf_counter()
    lowered = traced.lower()
    t2 = time.perf_counter()
    exe = lowered.compile()
    t3 = time.perf_counter()
    times = {}
    for name, first in (("first_ms", True), ("later_ms", False)):
        call = (window, out, jnp.bool_(first))
        jax.block_until_ready(exe(*call))
        ts = []
        for _ in range(calls):
            s = time.perf_counter()
            jax.block_until_ready(exe(*call))
            ts.append(1e3 * (time.perf_counter() - s))
        times[name] = float(np.median(ts))
    return {"bench": "refine_compile", "spelling": spelling, "config": cfg.name, "size": [m.height, m.width],
            "window_len": m.window_len, "stride": stride, "levels": a.refine_levels, "iters": a.refine_iters,
            "jacobian": a.refine_jacobian, "trace_s": t1 - t0, "lower_s": t2 - t1, "xla_compile_s": t3 - t2,
            "total_s": t3 - t0, "calls": calls, **times}


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ckpt", default=None, help="model whose config is measured (default: the shipped one)")
    p.add_argument("--config", default=None, help="a configs/NAME.py instead of a model (a test's small config)")
    p.add_argument("--spellings", default=",".join(SPELLINGS), help=f"comma-separated (default {','.join(SPELLINGS)})")
    p.add_argument("--runs", type=int, default=1, help="fresh processes per spelling, alternating (default 1)")
    p.add_argument("--calls", type=int, default=20, help="timed calls per window kind (default 20)")
    p.add_argument("--out", default=None, help="append the JSON lines to this file")
    p.add_argument("--one", default=None, help=argparse.SUPPRESS)  # internal: measure one spelling here
    args = p.parse_args(argv)
    if args.one:
        print(json.dumps(measure(args.one, args.ckpt, args.config, args.calls)))
        return []

    from meta_grad import fresh_rows

    extra = ["--calls", str(args.calls)] + (["--ckpt", args.ckpt] if args.ckpt else [])
    extra += ["--config", args.config] if args.config else []
    return fresh_rows(__file__, "--spellings", args.spellings, SPELLINGS, extra, args.runs, args.out)


if __name__ == "__main__":
    main()
