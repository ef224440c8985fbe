"""Shared by the experiment scripts: zoo checkpoints, targets, and the run -> table -> plot path.

Every script pretrains the zoo models it needs (resuming or skipping finished ones, see zoo.py),
adapts its rows on its targets for each seed with `jaxvo.compare`, and writes
`experiments/results/<name>.json`, `<name>.md` and `<name>.png`. Adaptation runs already on disk
(`experiments/out/<name>/...`) are read back, so an interrupted script resumes.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import zoo

from jaxvo import compare

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
OUT = HERE / "out"
FRAMES = 240  # frames per target sequence (24 s at 10 Hz, about 190 m of driving)
SIZE = (32, 96)  # the mini config's input size; targets are rendered at it


def ckpt(model: str):
    """`seed -> run directory` of a zoo model."""
    return lambda seed: zoo.run_dir(model, seed)


def kitti_targets(preset: str, seqs=("09", "10"), frames: int = FRAMES) -> list[compare.Target]:
    return [compare.Target(preset, s, frames, SIZE) for s in seqs]


def parser(doc: str, seeds: str = "0,1,2") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=doc.splitlines()[0])
    p.add_argument("--seeds", default=seeds, help=f"pretraining seeds (default {seeds})")
    p.add_argument("--no-progress", action="store_true")
    return p


def run(name: str, title: str, rows: list[compare.Row], targets: list[compare.Target], models: list[str],
        seeds: list[int], *, progress: bool, notes: str = "") -> list[dict]:
    """Pretrains `models` for `seeds`, runs the table, writes results; returns the summary."""
    t0 = time.perf_counter()
    for seed in seeds:
        for model in models:
            zoo.pretrain_model(model, seed, progress=progress)
    records = compare.run_rows(rows, targets, seeds, OUT / name, progress=progress)
    summary = compare.summarise(rows, records)
    configs = {m: compare_cfg(m) for m in models}
    notes = (notes + "\n\n" if notes else "") + (
        f"Models: the `mini` config (configs/mini.py: 32x96, N = 3, tiny networks, 2,000 steps) "
        f"pretrained by experiments/zoo.py on {zoo.SOURCE_FRAMES}-frame synthetic source sequences "
        f"00-08; targets: {', '.join(t.name for t in targets)}, {targets[0].frames} frames each.")
    compare.write_tables(RESULTS, name, title, summary, records, configs=configs, seeds=seeds, notes=notes,
                         wall_s=time.perf_counter() - t0)
    compare.plot_rows(RESULTS / f"{name}.png", rows, records, targets[0], seeds[0],
                      title=f"{title}: {targets[0].name}, seed {seeds[0]}")
    print(compare.markdown(summary))
    print(f"wrote {RESULTS / name}.md, .json, .png")
    return summary


def compare_cfg(model: str) -> dict:
    from jaxvo.config import to_dict

    source, overrides = zoo.MODELS[model]
    cfg, _ = zoo.model_config(model, 0)
    return {"source": source, "overrides": list(overrides), "config": to_dict(cfg)}
