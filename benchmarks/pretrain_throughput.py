"""Benchmark: pretraining throughput with the data pipeline included, and how long the step idles.

Runs `jaxvo.train.pretrain.pretrain` (what `jaxvo pretrain` runs: synthetic source windows,
host-side augmentation, the background prefetcher, checkpoints off until the end) for
`--steps` steps of `--config` into a temporary run directory, then reads its `metrics.jsonl`.
The first `--warmup` steps (compilation and the prefetcher's first batches) are left out.
One JSON line with the machine, versions and shapes:

- `steps_per_s`, `frames_per_s` (windows x frames a window: what the step consumes);
- `step_ms` (median wall time between two logged steps);
- `data_wait_ms` (median) and `idle_fraction`: the share of the wall time the step waited for
  its batch (`data_wait_s` of the log). 0 means the prefetcher always had a batch ready.

    python benchmarks/pretrain_throughput.py --steps 60      # the shipped model's config
    python benchmarks/pretrain_throughput.py --config configs/mini_batch8.py --steps 60 --out benchmarks/results.jsonl
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from meta_grad import emit, machine  # noqa: E402  (the shared machine header)

from jaxvo import config  # noqa: E402
from jaxvo.config import train_stride  # noqa: E402
from jaxvo.train.logging import METRICS_FILE  # noqa: E402
from jaxvo.train.pretrain import pretrain  # noqa: E402

SHIPPED = Path(__file__).resolve().parents[1] / "configs" / "mini_batch8_wide_jitter.py"


def parse(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default=str(SHIPPED), help="preset or config file (default: the shipped model's, "
                                                         "configs/mini_batch8_wide_jitter.py)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    p.add_argument("--steps", type=int, default=60, help="steps to run (default 60)")
    p.add_argument("--warmup", type=int, default=10, help="first steps left out (default 10)")
    p.add_argument("--seqs", default="00,01", help="source sequences (default 00,01; rendered once)")
    p.add_argument("--out", help="also append the JSON line to this file")
    a = p.parse_args(argv)
    if a.steps <= a.warmup + 1:
        p.error(f"--steps {a.steps}: expected more than --warmup + 1 = {a.warmup + 1}")
    return a


def summarise(rows: list[dict], warmup: int, frames_per_step: int) -> dict:
    """Throughput and idle time from the step rows of `metrics.jsonl` after `warmup` steps."""
    steps = [r for r in rows if "loss" in r and r["step"] > warmup]
    times = [r["time"] for r in steps]
    gaps = [b - a for a, b in zip(times, times[1:])]
    wall = times[-1] - times[0]
    waits = [r["data_wait_s"] for r in steps[1:]]
    rate = (len(steps) - 1) / wall
    return {"steps_timed": len(steps) - 1, "steps_per_s": rate, "frames_per_s": rate * frames_per_step,
            "step_ms": 1e3 * statistics.median(gaps), "data_wait_ms": 1e3 * statistics.median(waits),
            "idle_fraction": sum(waits) / wall}


def main(argv=None) -> dict:
    a = parse(argv)
    cfg = config.override(config.load_config(a.config), a.set)
    cfg = dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, steps=a.steps, checkpoint_every=a.steps,
                                                             val_every=0))
    window = cfg.model.window_len + train_stride(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        pretrain(cfg, Path(tmp) / "run", seqs=a.seqs.split(","), progress=False)
        rows = [json.loads(line) for line in (Path(tmp) / "run" / METRICS_FILE).read_text().splitlines()]
    m = cfg.model
    row = {"bench": "pretrain_throughput", **machine(), "config": cfg.name, "objective": cfg.train.objective,
           "batch": cfg.train.batch_size, "window_frames": window, "height": m.height, "width": m.width,
           "window_len": m.window_len, "lstm_unroll": m.lstm_unroll, "overrides": list(a.set), "steps": a.steps,
           "warmup": a.warmup, **summarise(rows, a.warmup, cfg.train.batch_size * window)}
    emit(row, a.out)
    return row


if __name__ == "__main__":
    main()
