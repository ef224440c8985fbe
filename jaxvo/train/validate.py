"""Validation while pretraining: VO and depth metrics on a held-aside synthetic sequence.

Every `train.val_every` steps the current parameters and source statistics `F_s` run frozen
(`online="none"`, the run-time settings of the config) over a sequence that is in neither the
source set (00-08) nor the experiments' targets (09, 10): `train.val_seq` of the source preset,
`train.val_frames` frames, rendered at the model's size with the renderer's true depth. The
result (`t_err`, `r_err` with scale alignment and segments of a quarter and a half of the path,
ATE, and depth `abs_rel`, `rmse`, `delta1` with per-image median scaling against the true depth,
80 m cap) is a `{"step", "val": {...}}` row of `metrics.jsonl`, and `val_curve.png` in the run
directory is redrawn from those rows, so a user can choose a checkpoint from the curve.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import cv2
import numpy as np

from jaxvo.config import Config

VAL_PRESET = "town_sunny"
CURVE_FILE = "val_curve.png"


def validation_sequence(cfg: Config, *, root=None, progress: bool = False):
    """The held-aside sequence (`train.val_seq` of `town_sunny`, `train.val_frames` frames)."""
    from jaxvo.data import open_sequence
    from jaxvo.data.synth import ensure_dataset

    t = cfg.train
    data = ensure_dataset(VAL_PRESET, seqs=[t.val_seq], frames=t.val_frames, size=(cfg.model.height, cfg.model.width),
                          seed=0, root=root, progress=progress)
    return open_sequence(t.val_seq, data_root=data)


class Validator:
    """`validator(params, source_stats) -> dict` of VO and depth metrics on one sequence.

    The frozen step is compiled once (on the first call) and reused at every validation.
    """

    def __init__(self, cfg: Config, graphdef, seq, out_dir):
        from jaxvo.meta.online import for_sequence, make_step

        self.cfg = for_sequence(dataclasses.replace(cfg, adapt=dataclasses.replace(cfg.adapt, online="none")), seq.kind)
        self.graphdef, self.seq, self.out_dir = graphdef, seq, Path(out_dir)
        self.step = make_step(graphdef, self.cfg, online="none")
        if not seq.has_depth:
            raise ValueError(f"validation sequence {seq.name}: no true depth to validate against")

    def __call__(self, params, source_stats) -> dict:
        from jaxvo.eval.depth import depth_errors
        from jaxvo.run.adapt import adapt_sequence

        gts, ests = [], []

        def sink(i: int, depth: np.ndarray) -> None:
            gt = self.seq.load_depth(i)
            if depth.shape != gt.shape:
                depth = cv2.resize(depth, (gt.shape[1], gt.shape[0]), interpolation=cv2.INTER_LINEAR)
            gts.append(gt)
            ests.append(depth)

        m = adapt_sequence(self.seq, self.cfg, self.graphdef, params, source_stats, online="none",
                           out_dir=self.out_dir, step=self.step, progress=False, depth_sink=sink)
        d = depth_errors(gts, ests, scaling="median")
        return {"t_err": m.get("t_err"), "r_err": m.get("r_err"), "ate_rmse": m.get("ate_rmse"),
                "abs_rel": d["abs_rel"], "rmse": d["rmse"], "delta1": d["delta1"],
                "sequence": f"{VAL_PRESET}/{self.seq.name}", "frames": m["frames"]}


def read_curve(run_dir) -> list[dict]:
    """The `{"step", "val"}` rows of a run's `metrics.jsonl`, in order."""
    path = Path(run_dir) / "metrics.jsonl"
    rows = []
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and isinstance(row.get("val"), dict):
                rows.append(row)
    return rows


def plot_curve(run_dir) -> Path | None:
    """Draws `val_curve.png` (t_err, r_err and depth abs rel over steps); None without rows."""
    rows = read_curve(run_dir)
    if not rows:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [r["step"] for r in rows]
    keys = (("t_err", "t_err (%)"), ("r_err", "r_err (deg/100 m)"), ("abs_rel", "depth abs rel"))
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.2))
    for ax, (k, label) in zip(axes, keys):
        ax.plot(steps, [np.nan if r["val"].get(k) is None else r["val"][k] for r in rows], "o-", ms=3)
        ax.set_xlabel("pretraining step")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    fig.suptitle(f"validation on {rows[-1]['val'].get('sequence', '?')} (frozen, scale-aligned)")
    fig.tight_layout()
    out = Path(run_dir) / CURVE_FILE
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, out)
    return out
