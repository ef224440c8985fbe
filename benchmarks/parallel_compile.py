"""Benchmark: does compiling the online step as two programs at once shorten the cold start?

`jaxvo adapt --online meta` with the shipped model compiles one program: the meta step and the
pose refinement of its outputs (`jaxvo.meta.online.make_step`). Split in two, the adaptation
step (`adapt.refine_levels = 0`) and the refinement (`refine_outputs` jitted alone), the two are
independent to compile, and two threads could compile them on two cores. Three ways, each in a
fresh process with nothing cached (`JAXVO_XLA_CACHE=off`):

- `full`: the shipped step, one program (what `jaxvo adapt` compiles);
- `seq`: the two programs one after the other;
- `par`: the two programs in two threads at once.

Each row gives the seconds of each program (trace, lower and XLA compile together), the wall
time of them all (`wall_s`), and the process's CPU seconds over that time (`cpu_s`, user and
system): `cpu_s / wall_s` near 2 says that XLA already compiles one program on both cores.

    python benchmarks/parallel_compile.py --runs 1 --out benchmarks/results/parallel-compile.jsonl
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

WAYS = ("full", "seq", "par")


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def measure(way: str, ckpt: str | None, config_path: str | None = None) -> dict:
    """One way's row, in this process (a config file: its networks at random init)."""
    import jax
    import jax.numpy as jnp

    from jaxvo import config, model_io
    from jaxvo.config import override
    from jaxvo.meta.online import for_sequence, init_online_state, make_step, refine_outputs
    from jaxvo.run.demo import shipped_model

    if config_path:
        from jaxvo.nets import model

        cfg = config.load_config(config_path)
        graphdef, params, stats = model.init(jax.random.PRNGKey(0), cfg.model)
    else:
        pre = model_io.load(ckpt or shipped_model())
        cfg, graphdef, params, stats = pre.cfg, pre.graphdef, pre.params, pre.source_stats
    cfg = for_sequence(cfg, "kitti")  # a driving sequence's step
    m = cfg.model
    if not cfg.adapt.refine_levels:
        raise SystemExit(f"parallel_compile: {cfg.name} has no refinement (adapt.refine_levels = 0)")
    first_order = cfg.meta.first_order
    plain = override(cfg, ["adapt.refine_levels=0", "adapt.refine_far_weight=0.0", "adapt.refine_tilt=False",
                           "adapt.refine_lateral_zero=off"])
    state = init_online_state(params, stats, cfg, online="meta")
    window = {"images": jnp.zeros((1, m.window_len, m.height, m.width, 3), jnp.float32), "K": jnp.eye(3)[None]}
    p = m.window_len - 1
    out = {"T_prev_cur": jnp.tile(jnp.eye(4)[None], (p, 1, 1)), "depth": jnp.ones((m.window_len, m.height, m.width))}
    which = jnp.ones((p,), bool)

    def step_program(c):
        step = make_step(graphdef, c, online="meta", first_order=first_order)
        jitted, _ = step.program(state, window)
        return lambda: jitted.trace(state, window).lower().compile()

    def refine_program():
        return jax.jit(lambda w, o, k: refine_outputs(w, o, cfg.adapt, which=k)).trace(window, out, which).lower().compile()

    secs: dict[str, float] = {}

    def timed(name, fn):
        t = time.perf_counter()
        fn()
        secs[name] = time.perf_counter() - t

    cpu0, t0 = _cpu(), time.perf_counter()
    if way == "full":
        timed("full_s", step_program(cfg))
    elif way == "seq":
        timed("step_s", step_program(plain))
        timed("refine_s", refine_program)
    else:
        th = threading.Thread(target=timed, args=("refine_s", refine_program))
        th.start()
        timed("step_s", step_program(plain))
        th.join()
    wall, cpu = time.perf_counter() - t0, _cpu() - cpu0
    return {"bench": "parallel_compile", "way": way, "config": cfg.name, "size": [m.height, m.width],
            "window_len": m.window_len, "first_order": first_order, "levels": cfg.adapt.refine_levels,
            **secs, "wall_s": wall, "cpu_s": cpu, "cores_busy": cpu / wall}


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ckpt", default=None, help="model measured (default: the shipped one)")
    p.add_argument("--config", default=None, help="a configs/NAME.py instead of a model (a test's small config)")
    p.add_argument("--ways", default=",".join(WAYS), help=f"comma-separated (default {','.join(WAYS)})")
    p.add_argument("--runs", type=int, default=1, help="fresh processes per way, alternating (default 1)")
    p.add_argument("--out", default=None, help="append the JSON lines to this file")
    p.add_argument("--one", default=None, help=argparse.SUPPRESS)  # internal: measure one way here
    args = p.parse_args(argv)
    if args.one:
        print(json.dumps(measure(args.one, args.ckpt, args.config)))
        return []

    from meta_grad import fresh_rows

    extra = (["--ckpt", args.ckpt] if args.ckpt else []) + (["--config", args.config] if args.config else [])
    return fresh_rows(__file__, "--ways", args.ways, WAYS, extra, args.runs, args.out)


if __name__ == "__main__":
    main()
