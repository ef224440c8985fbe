"""Issue 12's table for the shipped model on driving sequences that no choice was made on.

Every refinement, filter and weight of the shipped model was chosen on sequences 09, 10, 12 and
13 of town_fog, town_dusk and town_photo. Sequences 14 and 15 of the same presets (600 frames at
64x192, never rendered before the sixteenth session) are a held-out test of all of it.
`experiments/heldout_vo.sh OUT` runs, per sequence, the classical baseline at 64x192 and at
128x416, and the shipped model frozen, naive and meta online with `adapt.ground_attitude=off`
and `--save-depth`, then the road attitude filter offline on each run's own depths
(`experiments/ground_offline.py`, gains 0 and 0.02: the same poses without and with it; the
online filter equals the offline one to the depth files' rounding). This script copies each
run's `metrics.json` (without its bulky keys) and `ground.jsonl` into `RESULTS` (with `--collect
OUT`) and prints the tables from there.

    bash experiments/heldout_vo.sh /tmp/heldout && python experiments/heldout_table.py --collect /tmp/heldout
    python experiments/heldout_table.py    # the tables from experiments/results/heldout_14_15
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results" / "heldout_14_15"
SEQS, PRESETS = ("14", "15"), ("fog", "dusk", "photo")
MODES = {"none": "learned, frozen", "naive": "learned, naive online", "meta": "learned, meta online"}
BULKY = ("update_norm", "inner_norm", "inner_over_update", "align_drift")
CLASSICAL = {"classical": "classical (KLT + E), 64x192", "classical416": "classical (KLT + E), 128x416"}


def collect(src: Path) -> None:
    if not any((src / f"{p}_{s}").is_dir() for p in PRESETS for s in SEQS):
        raise SystemExit(f"{src}: no <preset>_<seq> run directories of experiments/heldout_vo.sh "
                         f"(expected e.g. {src / 'fog_14'})")
    for p in PRESETS:
        for s in SEQS:
            for run in (*CLASSICAL, *MODES):
                m = src / f"{p}_{s}" / run / "metrics.json"
                if not m.exists():
                    continue
                dest = RESULTS / f"{p}_{s}" / run
                dest.mkdir(parents=True, exist_ok=True)
                d = json.loads(m.read_text())
                for k in BULKY:  # per-window lists; their medians stay
                    d.pop(k, None)
                (dest / "metrics.json").write_text(json.dumps(d, indent=1, sort_keys=True) + "\n")
                g = m.parent / "ground.jsonl"
                if g.exists():
                    shutil.copy(g, dest / "ground.jsonl")


def _ground(run: Path) -> dict[float, dict]:
    return {r["gain"]: r for r in map(json.loads, (run / "ground.jsonl").read_text().splitlines())}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--collect", type=Path, metavar="OUT", help="copy experiments/heldout_vo.sh's runs in OUT first")
    a = p.parse_args()
    if a.collect:
        collect(a.collect)
    means: dict[str, list[tuple[float, float]]] = {}
    for s in SEQS:
        for p in PRESETS:
            base = RESULTS / f"{p}_{s}"
            if not (base / "meta" / "ground.jsonl").exists():
                continue
            lengths = json.loads((base / "none" / "metrics.json").read_text())["eval"]["lengths"]
            print(f"\n**town_{p}/{s}** (600 frames at 64x192; segments "
                  f"{' and '.join(f'{x:.1f}' for x in lengths)} m)\n")
            print("| row | t_err % | r_err deg/100 m | without the road filter | depth abs rel |\n|---|---|---|---|---|")
            for run, label in CLASSICAL.items():
                d = json.loads((base / run / "metrics.json").read_text())
                print(f"| {label} | {d['t_err']:.2f} | {d['r_err']:.2f} | | n/a |")
                means.setdefault(label, []).append((d["t_err"], d["r_err"]))
            frozen = None
            for mode, label in MODES.items():
                g = _ground(base / mode)
                on, off = g[0.02], g[0.0]
                depth = json.loads((base / mode / "metrics.json").read_text())["depth"]["errors"]["abs_rel"]
                frozen = on["t_err"] if mode == "none" else frozen
                ratio = "" if mode == "none" else f" ({on['t_err'] / frozen:.2f}x frozen)"
                print(f"| {label} | {on['t_err']:.2f}{ratio} | {on['r_err']:.2f} | "
                      f"{off['t_err']:.2f} / {off['r_err']:.2f} | {depth:.3f} |")
                means.setdefault(label, []).append((on["t_err"], on["r_err"]))
                means.setdefault(label + ", without the filter", []).append((off["t_err"], off["r_err"]))
    n = len(means.get(MODES["meta"], []))
    if n:
        print(f"\n**Mean of the {n} held-out sequences** (t_err % / r_err deg/100 m)\n")
        print("| row | mean | median t_err |\n|---|---|---|")
        for label, v in means.items():
            print(f"| {label} | {statistics.mean(x[0] for x in v):.2f} / {statistics.mean(x[1] for x in v):.2f} | "
                  f"{statistics.median(x[0] for x in v):.2f} |")
        meta, fr = means[MODES["meta"]], means[MODES["none"]]
        c = means[CLASSICAL["classical"]], means[CLASSICAL["classical416"]]
        print(f"\nmeta online <= 0.7x frozen t_err: {sum(m[0] <= 0.7 * f[0] for m, f in zip(meta, fr))} / {n}; "
              f"below the 64x192 baseline in both: {sum(m[0] < b[0] and m[1] < b[1] for m, b in zip(meta, c[0]))} / {n}; "
              f"below the 128x416 baseline in both: {sum(m[0] < b[0] and m[1] < b[1] for m, b in zip(meta, c[1]))} / {n}")


if __name__ == "__main__":
    main()
