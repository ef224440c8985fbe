"""Benchmark: `jaxvo adapt` frames per second per online mode, against window length and resolution.

For every resolution `H x W` in `--sizes`, window length `N` in `--windows` and mode in `--modes`
(`none` frozen, `naive` Eq. 2, `meta_exact` / `meta_first_order` Eq. 3), runs
`jaxvo.run.adapt.adapt_sequence` (what `jaxvo adapt` runs: batch 1, windows
`{'images' (1, N, H, W, 3), 'K' (1, 3, 3)}` `stride` frames apart, Adam updates, poses written
per frame, evaluation at the end) over a synthetic `town_fog` sequence 09 of `--frames` frames
rendered at `H x W`, with random-init weights or `--ckpt`. The step comes from `make_step`, built
once per run, and is wrapped to block on its outputs and record the resident set after every
window. One JSON line per run, with the machine, versions and shapes:

- `fps`: frames per second of wall time, compile excluded (adapt_sequence's definition), and
  `step_ms` (median), `compile_s` (first step minus the median), `wall_s`;
- `peak_rss_mb`: the process's peak resident set (`ru_maxrss`, compile included). It is per run
  only with `--isolate` (a fresh process per run); otherwise it is the running peak so far;
- "allocates nothing new per frame": `rss_q1_mb` (after the first quarter of the windows, at
  the earliest the second) vs `rss_end_mb` (after the last), their difference per frame
  `rss_growth_kb_per_frame`, `rss_rising_windows` (windows after the first quarter at which the
  resident set rose), `rss_trace_mb` (after windows 1, quarter, half, three quarters, last),
  and `flat` unless the growth is at least `FLAT_KB_PER_FRAME` per frame *and* came at more
  than half of those windows (a steady per-frame allocation, not a one-off allocator step).
  Use enough frames (the default 60 or more; 300 for a tight bound);
- `traces`: compiled entries of the step (1; `make_step` also enforces a single trace with
  `chex.assert_max_traces`).

    python benchmarks/online_fps.py --config cpu --windows 3,5 --sizes 64x208,128x416 --isolate --out benchmarks/results.jsonl
    python benchmarks/online_fps.py --config tiny --windows 3 --sizes 32x96 --modes none --frames 8   # smoke run
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import jax

from meta_grad import emit, machine, rss_mb  # noqa: E402  (the shared machine header and RSS probe)

MODES = {"none": ("none", False), "naive": ("naive", False), "meta_exact": ("meta", False), "meta_first_order": ("meta", True)}
FLAT_KB_PER_FRAME = 64.0  # resident-set growth per frame still counted as "nothing new per frame"


def _sizes(text: str) -> list[tuple[int, int]]:
    """`'32x96,64x208'` -> `[(32, 96), (64, 208)]` (H, W in px)."""
    try:
        return [tuple(int(v) for v in s.lower().split("x")) for s in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected HxW[,HxW...], e.g. 32x96,64x208") from None


def _ints(text: str) -> list[int]:
    """`'3,5'` -> `[3, 5]`."""
    try:
        return [int(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated integers") from None


def parse(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0], epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default="cpu", help="preset (tiny, cpu, paper) or configs/NAME.py (default cpu)")
    p.add_argument("--ckpt", default=None, metavar="RUN_DIR", help="pretrained params from a `jaxvo pretrain` run (its config; replaces --config)")
    p.add_argument("--windows", type=_ints, default=[3, 5], help="window lengths N (frames), default 3,5")
    p.add_argument("--sizes", type=_sizes, default=[(32, 96), (64, 208)], help="resolutions HxW (px), default 32x96,64x208")
    p.add_argument("--modes", default=",".join(MODES), help=f"comma-separated subset of {','.join(MODES)}")
    p.add_argument("--frames", type=int, default=60, help="frames of the synthetic sequence (default 60)")
    p.add_argument("--stride", type=int, default=None, help="adapt.stride, frames between windows (default: the config's)")
    p.add_argument("--preset", default="town_fog", help="synthetic preset (default town_fog)")
    p.add_argument("--seq", default="09", help="synthetic sequence id (default 09)")
    p.add_argument("--seed", type=int, default=0, help="random-init seed")
    p.add_argument("--isolate", action="store_true", help="one fresh process per run (per-run peak RSS)")
    p.add_argument("--cache", default=None, metavar="DIR", help="synthetic data cache (default $JAXVO_CACHE or ~/.cache/jaxvo/synth)")
    p.add_argument("--out", default=None, metavar="FILE", help="also append the JSON lines to FILE")
    p.add_argument("--child", default=None, help=argparse.SUPPRESS)  # --isolate: file for this run's row
    args = p.parse_args(argv)
    args.modes = args.modes.split(",")
    if bad := set(args.modes) - set(MODES):
        p.error(f"--modes: unknown {', '.join(sorted(bad))}; expected a subset of {','.join(MODES)}")
    if min(args.windows) < 2 or args.frames < max(args.windows):
        p.error(f"--windows must be >= 2 and --frames ({args.frames}) at least the largest window")
    return args


def base_model(args) -> tuple:
    """`(cfg, graphdef, params, source_stats, init)`; parameters do not depend on H, W or N."""
    if args.ckpt:
        from jaxvo import model_io

        pre = model_io.load(args.ckpt)
        return pre.cfg, pre.graphdef, pre.params, pre.source_stats, f"checkpoint {args.ckpt} step {pre.step}"
    from jaxvo import config
    from jaxvo.nets import model

    cfg = config.load_config(args.config)
    graphdef, params, stats = model.init(jax.random.PRNGKey(args.seed), cfg.model)
    return cfg, graphdef, params, stats, f"random init (seed {args.seed})"


def shaped(cfg, size: tuple[int, int], n: int, stride: int | None):
    """`cfg` at resolution `size` (H, W), window `n` and `stride` (None: keep the config's)."""
    model = dataclasses.replace(cfg.model, height=size[0], width=size[1], window_len=n)
    adapt = cfg.adapt if stride is None else dataclasses.replace(cfg.adapt, stride=stride)
    return dataclasses.replace(cfg, model=model, adapt=adapt)


def sequence(args, size: tuple[int, int]):
    """The synthetic benchmark sequence rendered at `size` (cached)."""
    from jaxvo.data import open_sequence
    from jaxvo.data.synth import ensure_dataset

    root = ensure_dataset(args.preset, seqs=[args.seq], frames=args.frames, size=size, seed=0, root=args.cache)
    return open_sequence(args.seq, data_root=root)


def run_one(args, base, size: tuple[int, int], n: int, mode: str) -> dict:
    """One `adapt_sequence` run -> its JSON row."""
    from jaxvo import config
    from jaxvo.meta.online import for_sequence, make_step
    from jaxvo.run.adapt import adapt_sequence

    cfg0, graphdef, params, stats, init = base
    cfg = shaped(cfg0, size, n, args.stride)
    online, first_order = MODES[mode]
    seq = sequence(args, size)
    cfg = for_sequence(cfg, seq.kind)
    step = make_step(graphdef, cfg, online=online, first_order=first_order)
    rss = []

    def recording(state, window):
        state, out = step(state, window)
        jax.block_until_ready(out)
        rss.append(rss_mb())
        return state, out

    with tempfile.TemporaryDirectory() as tmp:
        m = adapt_sequence(seq, cfg, graphdef, params, stats, online=online, first_order=first_order,
                           out_dir=tmp, step=recording, progress=False)
    # The first window includes the compile: the first-quarter mark is never before the second.
    q = min(max(len(rss) // 4, 2), len(rss))
    marks = sorted({0, q - 1, len(rss) // 2, (3 * len(rss)) // 4, len(rss) - 1})
    frames_after = max((len(rss) - q) * config.adapt_stride(cfg), 1)
    growth = rss[-1] - rss[q - 1]
    rising = sum(b > a for a, b in zip(rss[q - 1:], rss[q:]))
    per_frame_kb = 1024 * growth / frames_after
    # A per-frame allocation of FLAT_KB_PER_FRAME or more raises the resident set at (nearly)
    # every window; a one-off step (allocator, thread start) raises it at one or two.
    flat = per_frame_kb < FLAT_KB_PER_FRAME or rising <= (len(rss) - q) // 2
    return {
        "bench": "online_fps", "mode": mode, "online": online, "first_order": m["first_order"], "config": cfg.name,
        "height": size[0], "width": size[1], "window_len": n, "stride": config.adapt_stride(cfg), "frames": m["frames"],
        "windows": m["windows"], "fps": round(m["fps"], 3), "step_ms": round(m["step_ms"], 2),
        "compile_s": round(m["compile_s"], 2), "wall_s": round(m["wall_s"], 2), "peak_rss_mb": round(m["peak_rss_mb"], 1),
        "rss_q1_mb": round(rss[q - 1], 1), "rss_end_mb": round(rss[-1], 1), "rss_growth_mb": round(growth, 2),
        "rss_growth_kb_per_frame": round(per_frame_kb, 2), "rss_rising_windows": rising,
        "rss_trace_mb": {str(k + 1): round(rss[k], 1) for k in marks},  # after window k + 1
        "flat": bool(flat), "flat_kb_per_frame": FLAT_KB_PER_FRAME,
        "traces": step._cache_size(), "nonfinite_skips": m["nonfinite_skips"], "loss_mean": round(m["loss_mean"], 6),
        "lr": m["lr"], "inner_lr": m["inner_lr"], "beta": m["beta"], "init": init,
        "data": f"{args.preset} seq {args.seq} seed 0, {args.frames} frames at {size[0]}x{size[1]}",
        "isolated": bool(args.child),
    }


def _child_flags(args, size, n, mode) -> list[str]:
    """Flags that make a child process run exactly one configuration."""
    flags = {"config": args.config, "ckpt": args.ckpt, "windows": n, "sizes": f"{size[0]}x{size[1]}", "modes": mode,
             "frames": args.frames, "stride": args.stride, "preset": args.preset, "seq": args.seq, "seed": args.seed,
             "cache": args.cache}
    return [f"--{k}={v}" for k, v in flags.items() if v is not None]


def main(argv=None) -> list[dict]:
    """Runs every (size, N, mode); prints (and returns) the rows."""
    args = parse(argv)
    runs = [(size, n, mode) for size in args.sizes for n in args.windows for mode in args.modes]
    if args.child:
        (size, n, mode), = runs
        Path(args.child).write_text(json.dumps(run_one(args, base_model(args), size, n, mode)))
        return []
    rows = []
    base = None if args.isolate else base_model(args)
    for size in args.sizes:
        sequence(args, size)  # render before any timing or child process
    for size, n, mode in runs:
        if args.isolate:
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / "row.json"
                rc = subprocess.run([sys.executable, os.path.abspath(__file__), *_child_flags(args, size, n, mode),
                                     f"--child={path}"]).returncode
                row = json.loads(path.read_text()) if rc == 0 else {  # e.g. killed for memory: go on
                    "bench": "online_fps", "mode": mode, "height": size[0], "width": size[1], "window_len": n,
                    "error": f"child process exited with {rc}"}
        else:
            row = run_one(args, base, size, n, mode)
        row = {**row, "isolated": args.isolate, **machine()}
        emit(row, args.out)
        rows.append(row)
    return rows


if __name__ == "__main__":
    main()
