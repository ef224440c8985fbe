"""Benchmark: how long `jaxvo adapt` waits for its first step, cold and with the persistent cache.

For every mode in `--modes`, with a fresh, empty compilation cache (`$JAXVO_XLA_CACHE`), runs
`jaxvo adapt --online MODE` twice as separate processes over the same short synthetic sequence
(`town_fog` 09, `--frames` frames rendered at the model's size): the first process compiles the
step and writes it to the cache, the second has the same shapes and should only load it. One
JSON line per process, with the machine and versions:

- `compile_s`: the first step's time minus the median step (what `jaxvo adapt` reports in
  `metrics.json`): tracing, lowering and XLA's compile when cold; when warm, loading the
  executable that the cold process kept under jaxvo's own key (`jaxvo.aot`), with no tracing;
- `aot_files`: executables kept in the cache's `jaxvo-aot/` folder after the process;
- `process_s`: the whole command, imports, model loading, evaluation and plots included.

Issue 14's targets: cold <= 20 s, warm <= 3 s, at the shipped config.

    python benchmarks/cache_start.py --modes none,naive,meta --out benchmarks/results/cache_start.jsonl
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from meta_grad import emit, machine  # noqa: E402  (the shared machine header)


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ckpt", default=None, help="model (default: the shipped one)")
    p.add_argument("--modes", default="none,naive,meta", help="online modes, comma-separated")
    p.add_argument("--frames", type=int, default=20, help="frames of the sequence (default 20)")
    p.add_argument("--out", type=Path, default=None, help="append the JSON lines to this file")
    args = p.parse_args(argv)

    from jaxvo import model_io
    from jaxvo.run.demo import shipped_model

    ckpt = Path(args.ckpt) if args.ckpt else shipped_model()
    m = model_io.load(ckpt).cfg.model
    rows = []
    with tempfile.TemporaryDirectory(prefix="jaxvo-cache-start-") as tmp:
        tmp = Path(tmp)
        data = tmp / "data"
        subprocess.run([sys.executable, "-m", "jaxvo", "synth", "--preset", "town_fog", "--seq", "09",
                        "--frames", str(args.frames), "--size", f"{m.height}x{m.width}", "--out", str(data),
                        "--quiet"], check=True)
        for mode in [s.strip() for s in args.modes.split(",") if s.strip()]:
            cache = tmp / f"xla-{mode}"
            for run in ("cold", "warm"):
                out = tmp / f"{mode}-{run}"
                env = {**os.environ, "JAXVO_XLA_CACHE": str(cache)}
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "jaxvo", "adapt", "--seq", "09", "--data", str(data),
                                "--ckpt", str(ckpt), "--online", mode, "--out", str(out), "--no-progress"],
                               check=True, env=env, stdout=subprocess.DEVNULL)
                process_s = time.perf_counter() - t0
                metrics = json.loads((out / "metrics.json").read_text())
                rows.append({"bench": "cache_start", **machine(), "ckpt": ckpt.name,
                             "shape": f"{m.height}x{m.width}, N = {m.window_len}", "mode": mode,
                             "first_order": metrics.get("first_order"), "cache": run,
                             "cache_files": sum(1 for f in cache.rglob("*") if f.is_file()),
                             "aot_files": len(list(cache.glob("jaxvo-aot/*.xla"))),
                             "compile_s": round(metrics["compile_s"], 2), "step_ms": round(metrics["step_ms"], 1),
                             "process_s": round(process_s, 1), "frames": args.frames})
                emit(rows[-1], args.out)
    return rows


if __name__ == "__main__":
    main()
