"""Training progress: a JSON-lines metrics log in the run directory and a tqdm bar.

`RUN_DIR/metrics.jsonl` gets one JSON object per logged step (`step`, `loss`, ..., and
`steps_per_s` since the first logged step of this process, so without compilation), appended
and flushed as it goes, so a resumed run continues the same file: on resuming from step `start`
the rows after `start` (steps the interrupted process ran past its last checkpoint, which the
resumed run redoes) and a line cut short by a crash are dropped first.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

from tqdm.auto import tqdm

from jaxvo.atomic import write_atomic

METRICS_FILE = "metrics.jsonl"


def _plain(v):
    v = v.item() if hasattr(v, "item") else v
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _truncate_after(path: Path, step: int) -> None:
    """Keeps the rows of `path` up to `step` that parse (atomically rewritten, only if needed)."""
    lines = path.read_text().splitlines()
    keep = []
    for line in lines:
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut short by a crash
        if isinstance(row, dict) and row.get("step", 0) <= step:
            keep.append(line)
    if len(keep) != len(lines):
        write_atomic(path, "".join(line + "\n" for line in keep))


class Progress:
    """Metrics log plus progress bar (step, loss, steps/s, ETA) for steps `start .. total`."""

    def __init__(self, run_dir, *, start: int, total: int, show: bool = True, write: bool = True):
        path = Path(run_dir) / METRICS_FILE
        if write and path.exists():
            _truncate_after(path, start)
        self.file = open(path, "a") if write else None
        self.bar = tqdm(total=total, initial=start, desc="pretrain", unit="step", disable=not show,
                        dynamic_ncols=True)
        self.last = start
        self.first = None  # (step, time) of the first logged step: rates exclude compilation

    def log(self, step: int, metrics: dict) -> dict:
        """Records `metrics` of the step that brought the state to `step`; returns the logged row."""
        now = time.perf_counter()
        if self.first is None:
            self.first = (step, now)
        rate = (step - self.first[0]) / (now - self.first[1]) if step > self.first[0] else None
        row = {"step": step, **{k: _plain(v) for k, v in metrics.items()}, "steps_per_s": rate,
               "time": time.time()}
        if self.file:
            self.file.write(json.dumps(row) + "\n")
            self.file.flush()
        self.bar.update(step - self.last)
        self.last = step
        loss = row.get("loss")
        self.bar.set_postfix(loss=f"{loss:.4f}" if loss is not None else "nan", refresh=False)
        return row

    def log_row(self, row: dict) -> None:
        """Appends a row as it is (e.g. `{"step", "val": {...}}`, validation), flushed."""
        clean = lambda v: {k: clean(x) for k, x in v.items()} if isinstance(v, dict) else _plain(v)
        if self.file:
            self.file.write(json.dumps(clean(row)) + "\n")
            self.file.flush()

    def close(self) -> None:
        self.bar.close()
        if self.file:
            self.file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
