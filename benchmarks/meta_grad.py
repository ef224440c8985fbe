"""Benchmark: forward, plain training step, exact and first-order meta-steps (Eq. 3).

Prints one JSON line per (config, step) with the machine, versions, shapes, compile time and
median step time over `--runs` runs after compile (`block_until_ready`), and peak RSS.

    python benchmarks/meta_grad.py --config cpu --runs 5
"""

from __future__ import annotations

import argparse
import functools
import json
import platform
import resource
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np

import jaxvo
from jaxvo import config
from jaxvo.meta import initial_state, meta_value_and_grad, naive_value_and_grad, task_loss
from jaxvo.nets import model


def _window(cfg, key, batch):
    m = cfg.model
    images = jax.random.uniform(key, (batch, m.window, m.height, m.width, 3))
    K = jnp.broadcast_to(jnp.array([[0.6 * m.width, 0, m.width / 2 - 0.5], [0, 0.6 * m.width, m.height / 2 - 0.5],
                                    [0, 0, 1.0]]), (batch, 3, 3))
    return {"images": images, "K": K}


def _time(fn, *args, runs):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    compile_s = time.perf_counter() - t0
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t0)
    return compile_s, statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="cpu")
    parser.add_argument("--batch", type=int, default=1)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--steps", default="forward,train,meta_first_order,meta_exact")
    args = parser.parse_args()
    cfg = config.load_config(args.config)
    graphdef, params, stats = model.init(jax.random.PRNGKey(0), cfg.model)
    state = initial_state(stats, cfg, args.batch)
    k1, k2 = jax.random.split(jax.random.PRNGKey(1))
    d_i, d_next = _window(cfg, k1, args.batch), _window(cfg, k2, args.batch)
    kw = dict(graphdef=graphdef, cfg=cfg, beta=cfg.meta.beta, carry_index=0)
    steps = {
        "forward": jax.jit(lambda p, s, d, _: task_loss(p, s, d, **kw)[0]),
        "train": jax.jit(lambda p, s, d, _: naive_value_and_grad(p, s, d, **kw)[1]),
        "meta_first_order": jax.jit(lambda p, s, d, dn: meta_value_and_grad(
            p, s, d, dn, alpha=cfg.meta.inner_lr, first_order=True, **kw)[1]),
        "meta_exact": jax.jit(lambda p, s, d, dn: meta_value_and_grad(
            p, s, d, dn, alpha=cfg.meta.inner_lr, first_order=False, **kw)[1]),
    }
    m = cfg.model
    for name in args.steps.split(","):
        compile_s, median_s = _time(steps[name], params, state, d_i, d_next, runs=args.runs)
        print(json.dumps({
            "bench": "meta_grad", "step": name, "config": cfg.name, "batch": args.batch,
            "height": m.height, "width": m.width, "window": m.window,
            "params": model.num_params(params), "compile_s": round(compile_s, 3),
            "median_s": round(median_s, 4), "runs": args.runs,
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "machine": platform.processor() or platform.machine(), "cpus": jax.local_device_count(),
            "device": str(jax.devices()[0].device_kind), "jax": jax.__version__, "jaxvo": jaxvo.__version__,
            "numpy": np.__version__,
        }), flush=True)


if __name__ == "__main__":
    main()
