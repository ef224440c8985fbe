"""Training progress: a JSON-lines metrics log in the run directory and a tqdm bar.

`RUN_DIR/metrics.jsonl` gets one JSON object per logged step (`step`, `loss`, ..., and
`steps_per_s` since the first logged step of this process, so without compilation), appended
and flushed as it goes, so a resumed run continues the same file.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

from tqdm.auto import tqdm

METRICS_FILE = "metrics.jsonl"


def _plain(v):
    v = v.item() if hasattr(v, "item") else v
    return None if isinstance(v, float) and not math.isfinite(v) else v


class Progress:
    """Metrics log plus progress bar (step, loss, steps/s, ETA) for steps `start .. total`."""

    def __init__(self, run_dir, *, start: int, total: int, show: bool = True, write: bool = True):
        self.file = open(Path(run_dir) / METRICS_FILE, "a") if write else None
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

    def close(self) -> None:
        self.bar.close()
        if self.file:
            self.file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
