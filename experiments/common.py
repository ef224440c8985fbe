"""Shared by the experiment scripts: zoo checkpoints, targets, and the run -> table -> plot path.

Every script pretrains the zoo models it needs (resuming or skipping finished ones, see zoo.py),
adapts its rows on its targets for each seed with `jaxvo.run.compare`, and writes
`experiments/results/<name>.json`, `<name>.md` and `<name>.png`. Adaptation runs already on disk
(`experiments/out/<name>/...`) are read back, so an interrupted script resumes.

`--config mini` (default) is the 2-core-CPU miniature; `--config paper` runs the same tables
at the paper's settings (128x416, N = 9, full networks, 20,000 steps: a GPU job), writing to
`results/paper/` and `out/paper/`.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import zoo

from jaxvo.run import compare
from jaxvo.runtime import enable_compilation_cache

enable_compilation_cache()  # reruns and scripts sharing a network skip recompiling

HERE = Path(__file__).resolve().parent

# Issue 12's targets: three driving looks unseen in pretraining (the source is town_sunny), and
# one TUM-layout indoor sequence, 10 s at 30 Hz.
DRIVING = ("town_fog", "town_dusk", "town_photo")
INDOOR, INDOOR_FRAMES = "room_fr2desk", 300


def indoor_target(size: tuple[int, int]) -> compare.Target:
    """`INDOOR` 00 for a model of `size` (H, W): rendered at 4:3 and resized by the loader, as
    real TUM frames would be."""
    h = max(size[0], 96)
    return compare.Target(INDOOR, "00", INDOOR_FRAMES, (h, h * 4 // 3))


@dataclasses.dataclass(frozen=True)
class Setup:
    """What the command line chose: base config, seeds, progress."""

    config: str
    seeds: tuple[int, ...]
    progress: bool
    collect: bool = False
    options: argparse.Namespace | None = None  # every parsed option, the script's own included

    @property
    def size(self) -> tuple[int, int]:
        m = zoo.model_config("meta", 0, self.config)[0].model
        return (m.height, m.width)

    @property
    def frames(self) -> int:
        """Frames per KITTI-layout target: the base config's `data.target_frames` (mini: 240)."""
        return zoo.model_config("meta", 0, self.config)[0].data.target_frames

    @property
    def results(self) -> Path:
        return HERE / "results" if self.config == "mini" else HERE / "results" / Path(self.config).stem

    @property
    def out(self) -> Path:
        return HERE / "out" if self.config == "mini" else HERE / "out" / Path(self.config).stem

    def ckpt(self, model: str):
        """`seed -> run directory` of a zoo model."""
        return lambda seed: zoo.run_dir(model, seed, self.config)

    def kitti_targets(self, preset: str, seqs=("09", "10")) -> list[compare.Target]:
        return [compare.Target(preset, s, self.frames, self.size) for s in seqs]

    def classical_rows(self, targets: list[compare.Target], native: tuple[int, int] | None) -> list[compare.Row]:
        """The classical baseline (`jaxvo baseline`) on the learned rows' images, and on the
        targets rendered at `native` px when that differs (the baseline may use full resolution)."""
        h, w = targets[0].size
        rows = [compare.baseline_row(f"classical (KLT + E), {h}x{w}", columns=(("online", "-"),))]
        if native is not None and tuple(native) != (h, w):
            rows.append(compare.baseline_row(f"classical (KLT + E), {native[0]}x{native[1]}", size=tuple(native),
                                             columns=(("online", "-"),)))
        return rows


def setup(doc: str, seeds: str = "0,1,2", add_arguments=None) -> Setup:
    """Parses `--seeds`, `--config`, `--no-progress`, `--collect`, and the script's own options
    (`add_arguments(parser)`; their values in `Setup.options`)."""
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("--seeds", default=seeds, help=f"pretraining seeds (default {seeds})")
    p.add_argument("--config", default="mini", help="base config: mini (default, CPU), paper (GPU), cpu, or a file")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--collect", action="store_true",
                   help="pretrain and adapt nothing: tabulate the runs already on disk (missing ones are left out)")
    if add_arguments is not None:
        add_arguments(p)
    a = p.parse_args()
    return Setup(a.config, tuple(int(s) for s in a.seeds.split(",")), not a.no_progress, a.collect, a)


def run(s: Setup, name: str, title: str, rows: list[compare.Row], targets: list[compare.Target],
        models: list[str], *, notes: str = "", pretrain: bool = True) -> list[dict]:
    """Pretrains `models` for the seeds (unless `pretrain=False`: the checkpoints on disk as they
    are), runs the table, writes results; returns the summary."""
    t0 = time.perf_counter()
    if not s.collect and pretrain:
        for seed in s.seeds:
            for model in models:
                zoo.pretrain_model(model, seed, base=s.config, progress=s.progress)
    records = compare.run_rows(rows, targets, s.seeds, s.out / name, progress=s.progress, run_missing=not s.collect)
    summary = compare.summarise(rows, records)
    configs = {m: model_record(m, s.config) for m in models}
    frames = zoo.model_config("meta", 0, s.config)[0].data.source_frames or "the preset's"
    notes = (notes + "\n\n" if notes else "") + (
        f"Models: the `{s.config}` config pretrained by experiments/zoo.py on {frames}-frame synthetic "
        f"source sequences 00-08; targets: {', '.join(t.name for t in targets)}, {targets[0].frames} "
        "frames each, unseen in pretraining.")
    seeds = sorted({r["seed"] for r in records}) or list(s.seeds)  # the seeds that have finished runs
    compare.write_tables(s.results, name, title, summary, records, configs=configs, seeds=seeds, notes=notes,
                         wall_s=time.perf_counter() - t0)
    compare.plot_rows(s.results / f"{name}.png", rows, records, targets[0], seeds[0],
                      title=f"{title}: {targets[0].name}, seed {seeds[0]}")
    print(compare.markdown(summary))
    print(f"wrote {s.results / name}.md, .json, .png")
    return summary


def model_record(model: str, base: str) -> dict:
    from jaxvo.config import to_dict

    source, overrides = zoo.MODELS[model]
    cfg, _ = zoo.model_config(model, 0, base)
    return {"source": source, "overrides": list(overrides), "config": to_dict(cfg)}
