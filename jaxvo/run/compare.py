"""Side-by-side online adaptation: models x modes x sequences x seeds, tabulated.

The harness of `jaxvo demo` and the scripts in `experiments/`. A `Row` names a pretrained model
(one checkpoint per seed), an online mode (`none`, `naive`, `meta`, exact or first-order) and
run-time overrides (e.g. `meta.feature_align=False`); `run_rows` adapts each row on each target
sequence with `jaxvo.run.adapt.adapt_sequence` (poses written as they are estimated, the
benchmark protocol of the sequence applied), compiling each distinct step once per process.
A classical row (`baseline_row`, online mode `classical`) runs `jaxvo.classical.run_baseline`
instead: no checkpoint, deterministic, so once per target (under the first seed), on the
target rendered at the row's `size` (default: the target's own images) at native resolution;
`summarise` reduces the runs to mean, spread and count over seeds; `write_tables` writes the
table as JSON and Markdown with the command, configs, seeds, machine and versions.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from jaxvo.eval.sequence import headline_keys
from jaxvo.runtime import machine


@dataclasses.dataclass(frozen=True)
class Row:
    """One row of an adaptation table.

    Attributes:
        label: the row's name in the table.
        ckpt: `seed -> checkpoint` (a run directory or an exported `.npz`).
        online: 'none', 'naive' or 'meta'.
        first_order: meta only: first-order meta-gradient (None: the checkpoint's config).
        overrides: run-time `meta.*` / `adapt.*` overrides, e.g. `("meta.feature_align=False",)`.
        columns: extra descriptive columns for the table (e.g. {"pretrain": "meta", "LSTM": "yes"}).
        size: classical rows only: (H, W) px to render the synthetic target at and process at
            (None: the target's own size).
    """

    label: str
    ckpt: Callable[[int], str | Path] | None
    online: str
    first_order: bool | None = None
    overrides: tuple[str, ...] = ()
    columns: tuple[tuple[str, str], ...] = ()
    size: tuple[int, int] | None = None


CLASSICAL = "classical"  # the online mode of a classical row


def baseline_row(label: str = "classical (KLT + E)", *, size: tuple[int, int] | None = None,
                 columns: tuple[tuple[str, str], ...] = ()) -> Row:
    """A row of the classical monocular baseline (`jaxvo baseline`), at `size` or the target's."""
    return Row(label, None, CLASSICAL, columns=columns, size=None if size is None else tuple(size))


@dataclasses.dataclass(frozen=True)
class Target:
    """A target sequence: a synthetic preset's sequence rendered at `size` with `frames` frames."""

    preset: str
    seq: str
    frames: int
    size: tuple[int, int]

    @property
    def name(self) -> str:
        return f"{self.preset}/{self.seq}"

    def open(self, progress: bool = False):
        from jaxvo.data.synth import open_synth

        return open_synth(self.preset, self.seq, frames=self.frames, size=self.size, seed=0, progress=progress)


def _gt_format(m: dict) -> str:
    """A run's `gt_format` (runs written before the field: their sequence kind says it)."""
    return m.get("gt_format", "tum" if m.get("kind") == "tum" else "kitti")


class _Steps:
    """Compiled online steps, one per (network, config, mode), shared by all rows of a process."""

    def __init__(self):
        self._steps = {}

    def get(self, graphdef, cfg, online: str, first_order: bool):
        from jaxvo.meta.online import RULES, make_step

        key = (graphdef, cfg, online, bool(first_order) and RULES[online].two_windows)
        if key not in self._steps:
            self._steps[key] = make_step(graphdef, cfg, online=online, first_order=key[3])
        return self._steps[key]


def run_rows(rows: Sequence[Row], targets: Sequence[Target], seeds: Sequence[int], out_dir, *,
             progress: bool = True, log: Callable[[str], None] = print, run_missing: bool = True) -> list[dict]:
    """Adapts every row on every target for every seed; returns one record per run.

    Each run writes `out_dir/<row>/s<seed>/<preset>_<seq>/` (poses_kitti.txt, poses_tum.txt,
    metrics.json). A run whose metrics.json already exists is read back instead of rerun, so an
    interrupted table resumes where it stopped; with `run_missing=False` only those are read
    (the table of what has finished).

    Returns:
        records `{label, seed, target, kind, online, first_order, fps, step_ms, compile_s, <headline
        metrics>, align, protocol, dir}`.
    """
    from jaxvo.meta.online import for_sequence  # the vehicle's motion model is the sequence's

    out_dir = Path(out_dir)
    steps = _Steps()
    seqs = {t: t.open(progress=progress) for t in targets}
    records = []
    classical = sum(r.online == CLASSICAL for r in rows)
    total = ((len(rows) - classical) * len(seeds) + classical) * len(targets)
    for seed in seeds:
        for row in rows:
            if row.online == CLASSICAL and seed != seeds[0]:
                continue  # deterministic: one run per target
            learned = None  # the row's (model, config, first_order) for this seed, loaded on first need
            for target in targets:
                run_dir = out_dir / _slug(row.label) / f"s{seed}" / f"{target.preset}_{target.seq}"
                done = run_dir / "metrics.json"
                if done.is_file():
                    m = json.loads(done.read_text())
                    if row.online != CLASSICAL:
                        learned = learned or _learned(row, seed, missing_ok=True)
                        if learned:  # a run whose model is gone has nothing to be checked against
                            _check_settings(done, m, for_sequence(learned[1], m.get("kind", "kitti")), row.online)
                elif not run_missing:
                    continue
                elif row.online == CLASSICAL:
                    log(f"[{len(records) + 1}/{total}] {row.label}, {target.name}")
                    m = _run_classical(row, target, seqs, run_dir, progress)
                else:
                    learned = learned or _learned(row, seed)
                    pre, cfg, first_order = learned
                    cfg = for_sequence(cfg, seqs[target].kind)  # the step and the record are the sequence's
                    log(f"[{len(records) + 1}/{total}] {row.label}, seed {seed}, {target.name}")
                    step = steps.get(pre.graphdef, cfg, row.online, first_order)
                    m = _run_learned(row, seed, seqs[target], cfg, pre, first_order, run_dir, step, progress)
                rec = {"label": row.label, "seed": seed, "target": target.name, "kind": m["kind"],
                       "online": m.get("online", CLASSICAL), "first_order": _first_order(m), "fps": m["fps"],
                       "step_ms": m["step_ms"], "compile_s": m.get("compile_s", 0.0), "align": m.get("align"),
                       "protocol": m.get("protocol"), "dir": str(run_dir),
                       "gt_format": _gt_format(m), **{k: m[k] for k in headline_keys(_gt_format(m)) if k in m}}
                if m.get("depth", {}).get("abs_rel") is not None:
                    rec["abs_rel"] = m["depth"]["abs_rel"]
                records.append(rec)
                log("      " + _brief(rec))
    return records


def _learned(row: Row, seed: int, *, missing_ok: bool = False):
    """A learned row's `(Pretrained, run config, first_order)` for `seed`; None when
    `missing_ok` and its model file is gone (else the loader's error, naming the file)."""
    from jaxvo import model_io
    from jaxvo.config import override

    try:
        pre = model_io.load(row.ckpt(seed))
    except FileNotFoundError:
        if missing_ok:
            return None
        raise
    cfg = override(pre.cfg, list(row.overrides))
    return pre, cfg, cfg.meta.first_order if row.first_order is None else row.first_order


def _check_settings(done: Path, m: dict, cfg, online: str) -> None:
    """Refuses a finished run on disk whose recorded settings differ from what its row would run
    now (a model file or a config changed since): its numbers would be read into the table."""
    from jaxvo.run.adapt import run_settings

    stale = [f"{k}: {m[k]!r} on disk, {v!r} now" for k, v in run_settings(cfg, online).items() if k in m and m[k] != v]
    if stale:
        raise ValueError(f"{done}: a finished run with other settings ({'; '.join(stale)}); delete "
                         f"{done.parent} to run it again, or write this table under another name")


def _run_learned(row: Row, seed: int, seq, cfg, pre, first_order: bool, run_dir: Path, step, progress: bool) -> dict:
    """One learned row on one target; with true depth, each frame's depth is scored as it comes
    (`DepthScore`: per-image median scaling) into metrics.json's `depth`."""
    from jaxvo.atomic import write_atomic
    from jaxvo.eval import to_json
    from jaxvo.eval.depth import DepthScore
    from jaxvo.run.adapt import adapt_sequence

    score = DepthScore(seq) if seq.has_depth else None
    m = adapt_sequence(seq, cfg, pre.graphdef, pre.params, pre.source_stats, online=row.online,
                       first_order=first_order, out_dir=run_dir, step=step, progress=progress, depth_sink=score,
                       info={"ckpt": str(row.ckpt(seed)), "ckpt_step": pre.step, "overrides": list(row.overrides)})
    if score is not None:
        m["depth"] = score.result()
        write_atomic(run_dir / "metrics.json", to_json(m) + "\n")
    return m


def _run_classical(row: Row, target: Target, seqs: dict, run_dir: Path, progress: bool) -> dict:
    """The classical baseline on `target` (rendered at `row.size` when given), native resolution."""
    from jaxvo.classical import BaselineConfig, run_baseline

    seq = seqs[target] if row.size is None else dataclasses.replace(target, size=row.size).open(progress=progress)
    return run_baseline(seq, BaselineConfig(), out_dir=run_dir, progress=progress,
                        info={"online": CLASSICAL, "rendered_size": list(seq.image_size)})


def _brief(rec: dict) -> str:
    keys = headline_keys(_gt_format(rec)) + ("abs_rel",)
    vals = ", ".join(f"{k} {rec[k]:.3f}" for k in keys if rec.get(k) is not None)
    return f"{vals}, {rec['fps']:.1f} fps"


def _first_order(m: dict) -> bool | None:
    """A run's meta-gradient; metrics.json written before the one name said `meta_grad`."""
    if "first_order" in m:
        return m["first_order"]
    legacy = m.get("meta_grad")
    return None if legacy is None else legacy == "first-order"


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in label).strip("_")


def mean_spread(values) -> dict:
    """`{mean, std, min, max, n}` of finite values (std with ddof=1 when n > 1, else 0)."""
    x = np.asarray([v for v in values if v is not None and np.isfinite(v)], np.float64)
    if x.size == 0:
        return {"mean": None, "std": None, "min": None, "max": None, "n": 0}
    return {"mean": float(x.mean()), "std": float(x.std(ddof=1)) if x.size > 1 else 0.0,
            "min": float(x.min()), "max": float(x.max()), "n": int(x.size)}


def summarise(rows: Sequence[Row], records: Sequence[dict]) -> list[dict]:
    """Per row: each target's headline metrics and fps reduced over seeds (`mean_spread`)."""
    out = []
    for row in rows:
        mine = [r for r in records if r["label"] == row.label]
        cells = {}
        for target in dict.fromkeys(r["target"] for r in mine):
            rs = [r for r in mine if r["target"] == target]
            depth = ("abs_rel",) if any("abs_rel" in r for r in records if r["target"] == target) else ()
            cells[target] = {k: mean_spread(r.get(k) for r in rs) for k in headline_keys(_gt_format(rs[0])) + depth + ("fps",)}
            cells[target]["seeds"] = sorted(r["seed"] for r in rs)
        out.append({"label": row.label, "online": row.online, "columns": dict(row.columns),
                    "first_order": row.first_order, "overrides": list(row.overrides), "targets": cells})
    return out


def _cell(s: dict | None, digits: int, n_max: int = 1) -> str:
    if s is None or s["mean"] is None:
        return "n/a"
    text = f"{s['mean']:.{digits}f} ± {s['std']:.{digits}f}" if s["n"] > 1 else f"{s['mean']:.{digits}f}"
    return text + (f" (n={s['n']})" if s["n"] < n_max else "")


_UNITS = {"t_err": ("t_err %", 2), "r_err": ("r_err °/100m", 2), "rpe_trans_rmse": ("RPE m/s", 4),
          "ate_rmse": ("ATE m", 3), "abs_rel": ("depth abs rel", 3), "fps": ("fps", 1)}


def markdown(summary: Sequence[dict]) -> str:
    """The summary as a Markdown table: descriptive columns, then metric columns per target.

    Cells are mean ± std over seeds; a cell over fewer seeds than the table's most says `(n=k)`;
    a row without a finished run on a target says `n/a`.
    """
    if not summary:
        return ""
    desc = list(summary[0]["columns"])
    metric_cols = []
    for s in summary:
        for t, cell in s["targets"].items():
            metric_cols += [(t, k) for k in cell if k not in ("fps", "seeds") and (t, k) not in metric_cols]
    n_max = max((c["n"] for s in summary for cell in s["targets"].values() for k, c in cell.items() if k != "seeds"),
                default=1)
    head = ["row", *desc] + [f"{t} {_UNITS[k][0]}" for t, k in metric_cols] + ["fps"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in summary:
        cells = [s["label"], *(s["columns"].get(c, "") for c in desc)]
        cells += [_cell(s["targets"].get(t, {}).get(k), _UNITS[k][1], n_max) for t, k in metric_cols]
        fps = mean_spread([c["fps"]["mean"] for c in s["targets"].values()])
        cells.append(_cell({**fps, "n": 1}, 1))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_tables(out_dir, name: str, title: str, summary: Sequence[dict], records: Sequence[dict], *,
                 configs: dict, seeds: Sequence[int], notes: str = "", wall_s: float | None = None,
                 command: str | None = None) -> tuple[Path, Path]:
    """Writes `out_dir/<name>.json` (everything) and `out_dir/<name>.md` (the table + provenance).

    `command` defaults to this process's command line, the script named relative to the
    working directory's repository (e.g. `python experiments/table1_outdoor.py --seeds 0,1,2`).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    env = machine()
    if command is None:
        script = _script(sys.argv[0])
        command = " ".join(([] if script == "jaxvo" else ["python"]) + [script, *sys.argv[1:]])
    doc = {"name": name, "title": title, "command": command, "seeds": list(seeds), "configs": configs,
           "environment": env, "wall_s": wall_s, "summary": list(summary), "runs": list(records),
           "notes": notes, "written": time.strftime("%Y-%m-%d %H:%M:%S")}
    jpath, mpath = out_dir / f"{name}.json", out_dir / f"{name}.md"
    jpath.write_text(json.dumps(doc, indent=1, default=float) + "\n")
    protocols = sorted({r["protocol"] for r in records if r.get("protocol")})
    aligns = sorted({r["align"] for r in records if r.get("align")})
    md = [f"## {title}", "", markdown(summary), "",
          f"Mean ± standard deviation over seeds {', '.join(map(str, seeds))} (pretraining seeds)"
          f"; alignment: {', '.join(aligns)}; protocol: {'; '.join(protocols)}.",
          "fps: frames per second of adaptation (forward, loss, backward, update), compile excluded, "
          f"mean over targets. Machine: {env['machine']} ({env['cores']} cores), {env['device']}, jax {env['jax']}."
          + (f" Wall time {wall_s / 60:.1f} min." if wall_s else ""),
          "", f"Command: `{command}`"]
    if any(r.get("online") == CLASSICAL for r in records):
        md += ["", "The classical row is `jaxvo baseline` (KLT tracks, essential matrix with MAGSAC++, "
               "recoverPose; unit steps, so the scale alignment is its only scale): deterministic, one run "
               "per target, at the resolution its label names; its fps include image loading."]
    if notes:
        md += ["", notes]
    mpath.write_text("\n".join(md) + "\n")
    return jpath, mpath


def _script(argv0: str) -> str:
    """`argv[0]` relative to the enclosing git checkout (or as given)."""
    p = Path(argv0).resolve()
    if p.name == "jaxvo":  # the console script
        return "jaxvo"
    for parent in p.parents:
        if (parent / ".git").exists():
            return str(p.relative_to(parent))
    return argv0


def plot_rows(path, rows: Sequence[Row], records: Sequence[dict], target: Target, seed: int, *, title: str) -> Path:
    """One trajectory plot of all rows on one target for one seed (aligned as evaluated)."""
    from jaxvo.eval import read_trajectory
    from jaxvo.eval.plots import plot_evaluation
    from jaxvo.eval.report import align_estimate, evaluate

    seq = target.open()
    gt = np.asarray(seq.gt_poses, np.float64)
    fmt = seq.gt_format
    ests, results = {}, {}
    for row in rows:
        rec = next((r for r in records if r["label"] == row.label and r["seed"] == seed and r["target"] == target.name), None)
        if rec is None or json.loads((Path(rec["dir"]) / "metrics.json").read_text()).get("eval_error"):
            continue  # not run, or a trajectory that cannot be aligned (a classical row that never moved)
        if fmt == "tum":
            from jaxvo.eval import Trajectory

            est = read_trajectory(Path(rec["dir"]) / "poses_tum.txt", "tum")
            g = Trajectory(gt, np.asarray(seq.stamps, np.float64))
            ests[row.label] = align_estimate(g, est, fmt="tum", align=rec["align"])[0]
        else:
            est = read_trajectory(Path(rec["dir"]) / "poses_kitti.txt", "kitti").poses
            ests[row.label] = align_estimate(gt, est, fmt="kitti", align=rec["align"])[0]
            m = json.loads((Path(rec["dir"]) / "metrics.json").read_text())
            results[row.label] = m.get("eval") or evaluate(gt, est, fmt="kitti", align=rec["align"])
    if fmt == "tum":  # TUM estimates have their own stamps; draw against gt positions only
        return Path(plot_evaluation(path, gt, ests, title=title))
    return Path(plot_evaluation(path, gt, ests, results=results, title=title))
