"""The shipped model's issue-12 table with and without pose refinement, from results on disk.

Reads `experiments/results/mini_batch8_wide_jitter_fullres_ft_online/vo_quality*.json` (the
classical rows, frozen, naive and meta online without refinement); the meta online rows with
one-level refinement from `online_rate_seq<id>_refine.json` of
`configs/mini_batch8_wide_jitter_fullres_ft_refine_online.py` and the frozen ones from
`frozen_refine_<preset>_<id>_metrics.json` beside them (`jaxvo adapt --online none --set
adapt.refine_levels=1`); and the frozen, naive (where `--naive` was run) and meta online rows
with refinement over three pyramid levels from `online_rate_seq<id>_refine3.json` of
`configs/mini_batch8_wide_jitter_fullres_ft_refine3_online.py` (the shipped model from the
eighth session to the tenth); and the meta online row whose refined poses are fed back into the inner step's
D_i (`adapt.refine_warp`, `adapt.refine_prior_on=d_i`, ninth session) from
`online_rate_seq<id>_warp_di.json` of `configs/mini_batch8_wide_jitter_fullres_ft_refine3_warp_online.py`;
and the meta online rows whose refinement holds the mirrored depth (`adapt.refine_depth_flip`,
and with `adapt.refine_mirror_pose`) or weighs its pixels by depth (`adapt.refine_far_weight=1`, `=3`: shipped since the eleventh),
tenth session, from `refine_variants/<tag>_town_<preset>_<id>_metrics.json`
(`jaxvo adapt` runs of the shipped model; their written depths are the shipped run's, whose abs
rel they show), and the frozen and naive online rows of c = 3 from
`frozen|naive_far_weight3_town_<preset>_<id>_metrics.json` (`jaxvo adapt --online none|naive` of the
shipped file).
Prints one markdown table and the counts against the targets for each refined meta online row.
With `--shipped`: issue 12's table for the shipped model alone (`SHIPPED`), one per sequence, with its
segment lengths, the classical rows and the depth's abs rel, and the indoor sequence.

    python experiments/refine_table.py [--shipped]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
BASE = HERE / "results" / "mini_batch8_wide_jitter_fullres_ft_online"
REF = HERE / "results" / "mini_batch8_wide_jitter_fullres_ft_refine_online"
REF3 = HERE / "results" / "mini_batch8_wide_jitter_fullres_ft_refine3_online"
WARP = HERE / "results" / "mini_batch8_wide_jitter_fullres_ft_refine3_warp_online"
VARIANTS = HERE / "results" / "refine_variants"
OFFLINE = HERE / "results" / "refine_offline" / "tilt.json"  # experiments/refine_offline.py on saved depths
# experiments/ground_offline.py on the anchor rows' runs: one JSON line per run, trajectory and
# gain (gain 0: the trajectory re-chained on SO(3)); the road attitude filter (`adapt.ground_attitude`)
GROUND = HERE / "results" / "ground_offline" / "rows.jsonl"
ANCHOR = "c = 3, quadratic tilt 1e-6, lateral zero, depth scale anchor 0.1"
# GROUND's rows shown, as (its tags by mode, gain): OFFLINE's keys they extend
GROUND_TAGS = {"frozen": "frozen", "naive": "naive_anchor", "meta": "meta_anchor"}
GROUND_SETS = {f"{ANCHOR}, on SO(3)": 0.0, f"{ANCHOR}, road attitude 0.02": 0.02}
# `OFFLINE`'s rows shown, each as its modes' labels; `SHIPPED` is the shipped refinement's
# (the plane tilt in the eleventh session; in the twelfth the quadratic with the vehicle's
# motion model, `adapt.refine_lateral_zero`; since the fourteenth with the updates' depth scale
# anchored to the frozen network's, `adapt.depth_scale_anchor`; since the sixteenth with the
# road attitude filter, `adapt.ground_attitude`, from `GROUND`), in `--shipped`.
OFFLINE_SETS = {"c = 3, tilt 1e-6": "c = 3, depth tilt", "c = 3, quadratic tilt 1e-6": "c = 3, quadratic tilt",
                "c = 3, quadratic tilt 1e-6, lateral zero": "c = 3, quadratic tilt, lateral zero",
                "c = 3, quadratic tilt 1e-6, lateral zero, loss lateral zero": "c = 3, quadratic tilt, lateral zero, loss lateral zero",
                "c = 3, quadratic tilt 1e-6, lateral zero, loss lateral zero, depth scale held":
                    "c = 3, quadratic tilt, lateral zero, loss lateral zero, depth scale held",
                ANCHOR: "c = 3, quadratic tilt, lateral zero, depth scale anchor 0.1",
                f"{ANCHOR}, on SO(3)": "c = 3, quadratic tilt, lateral zero, depth scale anchor 0.1, on SO(3)",
                f"{ANCHOR}, road attitude 0.02": "c = 3, quadratic tilt, lateral zero, depth scale anchor 0.1, road attitude 0.02"}
SHIPPED = f"{ANCHOR}, road attitude 0.02"
# the shipped model's indoor files, refine_variants/<mode>_<INDOOR[mode]>_room_fr2desk_00_metrics.json
# (a TUM sequence: the vehicle's motion model is off there; the frozen run has no updates, so the
# depth scale anchor does not change it, and its file is the quadratic tilt's)
INDOOR = {"frozen": "quad", "naive": "anchor", "meta": "anchor"}
MODE_LABELS = {"frozen": "frozen", "naive": "naive online", "meta": "meta online"}
OFFLINE_ROWS = {(key, mode): f"{MODE_LABELS[mode]} + refinement, 3 levels, {suffix}"
                for key, suffix in OFFLINE_SETS.items() for mode in MODE_LABELS}
FED = "meta online + refinement, 3 levels, fed back to D_i"
VARIANTS_ROWS = {"depth_flip": "meta online + refinement, 3 levels, mirrored depth",
                 "mirror_pose": "meta online + refinement, 3 levels, mirrored depth and pose",
                 "far_weight": "meta online + refinement, 3 levels, near pixels weighted down",
                 "far_weight3": "meta online + refinement, 3 levels, near pixels weighted down (c = 3)"}
# frozen and naive online rows of a variant (`frozen_<tag>`, `naive_<tag>`); the frozen one is the
# reference of that variant's 0.7x-frozen count. Their depth is the unrefined mode's.
FROZEN_VARIANTS = {"far_weight3": "frozen + refinement, 3 levels, near pixels weighted down (c = 3)"}
NAIVE_VARIANTS = {"far_weight3": "naive online + refinement, 3 levels, near pixels weighted down (c = 3)"}
SEQS, PRESETS = ("09", "10", "12", "13"), ("fog", "dusk", "photo")


def _offline() -> dict:
    """`OFFLINE`'s rows, `{set: {mode: {"town_<preset>/<id>": {"t_err", "r_err"[, "abs_rel"]}}}}`,
    with `GROUND_SETS` from `GROUND` (each with the depth abs rel of `ANCHOR`'s row of its mode:
    the filter changes the written poses only)."""
    rows = json.loads(OFFLINE.read_text())["rows"] if OFFLINE.exists() else {}
    lines = [json.loads(x) for x in GROUND.read_text().splitlines() if x.strip()] if GROUND.exists() else []
    for key, gain in GROUND_SETS.items():
        for mode, tag in GROUND_TAGS.items():
            for r in (x for x in lines if x["tag"] == tag and x["gain"] == gain):
                name = "town_{}/{}".format(*r["seq"].split("_"))
                d = {"t_err": r["t_err"], "r_err": r["r_err"]}
                if "abs_rel" in rows.get(ANCHOR, {}).get(mode, {}).get(name, {}):
                    d["abs_rel"] = rows[ANCHOR][mode][name]["abs_rel"]
                rows.setdefault(key, {}).setdefault(mode, {})[name] = d
    return rows


def _summary(path: Path) -> dict:
    return {r["label"]: r["targets"] for r in json.loads(path.read_text())["summary"]} if path.exists() else {}


def _row(summary: dict, prefix: str) -> dict | None:
    """The targets of the row whose label starts with `prefix` (one rate and stride a file)."""
    return next((v for k, v in summary.items() if k.startswith(prefix)), None)


def _cell(targets: dict | None, name: str) -> tuple[float, float, float] | None:
    t = (targets or {}).get(name)
    if t is None:
        return None
    depth = (t.get("abs_rel") or {}).get("mean")
    return t["t_err"]["mean"], t["r_err"]["mean"], float("nan") if depth is None else depth


def main() -> None:
    rows: dict[str, dict[str, tuple]] = {}
    offline = _offline()
    for seq in SEQS:
        base = _summary(BASE / ("vo_quality.json" if seq == "09" else f"vo_quality_seq{seq}.json"))
        ref = _summary(REF / f"online_rate_seq{seq}_refine.json")
        ref3 = _summary(REF3 / f"online_rate_seq{seq}_refine3.json")
        fed = _row(_summary(WARP / f"online_rate_seq{seq}_warp_di.json"), "meta online")
        meta_ref, meta_ref3, naive_ref3 = _row(ref, "meta online"), _row(ref3, "meta online"), _row(ref3, "naive online")
        for p in PRESETS:
            name = f"town_{p}/{seq}"
            for label, targets in base.items():
                rows.setdefault(label.replace("learned, ", ""), {})[name] = _cell(targets, name)
            rows.setdefault("meta online + refinement", {})[name] = _cell(meta_ref, name)
            rows.setdefault("frozen + refinement, 3 levels", {})[name] = _cell(ref3.get("frozen"), name)
            rows.setdefault("naive online + refinement, 3 levels", {})[name] = _cell(naive_ref3, name)
            rows.setdefault("meta online + refinement, 3 levels", {})[name] = _cell(meta_ref3, name)
            rows.setdefault(FED, {})[name] = _cell(fed, name)
            for tag, label in VARIANTS_ROWS.items():
                m = VARIANTS / f"{tag}_town_{p}_{seq}_metrics.json"
                if m.exists():
                    d, shipped = json.loads(m.read_text()), _cell(meta_ref3, name)
                    rows.setdefault(label, {})[name] = (d["t_err"], d["r_err"], shipped[2] if shipped else float("nan"))
            for mode, variants in (("frozen", FROZEN_VARIANTS), ("naive online", NAIVE_VARIANTS)):
                for tag, label in variants.items():
                    m = VARIANTS / f"{mode.split()[0]}_{tag}_town_{p}_{seq}_metrics.json"
                    unrefined = rows.get(mode, {}).get(name)  # refinement leaves the depth as it is
                    if m.exists():
                        d = json.loads(m.read_text())
                        rows.setdefault(label, {})[name] = (d["t_err"], d["r_err"],
                                                            unrefined[2] if unrefined else float("nan"))
            for (key, mode), label in OFFLINE_ROWS.items():
                unrefined = rows.get(MODE_LABELS[mode], {}).get(name)
                if name in offline.get(key, {}).get(mode, {}):
                    d = offline[key][mode][name]
                    rows.setdefault(label, {})[name] = (d["t_err"], d["r_err"], unrefined[2] if unrefined else float("nan"))
            m = REF / f"frozen_refine_town_{p}_{seq}_metrics.json"
            if m.exists():
                d = json.loads(m.read_text())
                frozen = rows.get("frozen", {}).get(name)  # refinement leaves the depth as it is
                rows.setdefault("frozen + refinement", {})[name] = (d["t_err"], d["r_err"], frozen[2] if frozen else float("nan"))
    order = [k for k in rows if k.startswith("classical")] + ["frozen", "frozen + refinement", "naive online",
                                                              "meta online", "meta online + refinement",
                                                              "frozen + refinement, 3 levels",
                                                              "naive online + refinement, 3 levels",
                                                              "meta online + refinement, 3 levels", FED,
                                                              *FROZEN_VARIANTS.values(),
                                                              *NAIVE_VARIANTS.values(), *VARIANTS_ROWS.values(),
                                                              *OFFLINE_ROWS.values()]
    print("| seq | row | fog | dusk | photo |\n|---|---|---|---|---|")
    for seq in SEQS:
        for label in order:
            cells = [rows.get(label, {}).get(f"town_{p}/{seq}") for p in PRESETS]
            fmt = ["-" if c is None else f"{c[0]:.2f} / {c[1]:.2f}" + ("" if c[2] != c[2] else f"; {c[2]:.3f}")
                   for c in cells]
            print(f"| {seq} | {label} | " + " | ".join(fmt) + " |")
    names = [f"town_{p}/{s}" for s in SEQS for p in PRESETS]
    for suffix, frozen in (("", ""), (", 3 levels", ", 3 levels"), (", 3 levels, fed back to D_i", ", 3 levels"),
                           *((label.removeprefix("meta online + refinement"),
                              FROZEN_VARIANTS[tag].removeprefix("frozen + refinement") if tag in FROZEN_VARIANTS else ", 3 levels")
                             for tag, label in VARIANTS_ROWS.items()),
                           *((OFFLINE_ROWS[key, "meta"].removeprefix("meta online + refinement"),
                              OFFLINE_ROWS[key, "frozen"].removeprefix("frozen + refinement")) for key in OFFLINE_SETS)):
        _counts(rows, names, suffix, frozen)


def _counts(rows: dict, names: list[str], suffix: str, frozen: str) -> None:
    """The targets' counts of the meta online row refined as `suffix` says, against the frozen
    row refined as `frozen` says."""
    mr = rows.get(f"meta online + refinement{suffix}", {})
    m, fr = rows["meta online"], rows.get(f"frozen + refinement{frozen}", {})
    done = [n for n in names if mr.get(n)]
    if not done:
        return
    mean = lambda d, i: sum(d[n][i] for n in done) / len(done)  # noqa: E731
    print(f"\nmeta + refinement{suffix} on {len(done)} sequences: mean {mean(mr, 0):.2f} / {mean(mr, 1):.2f} "
          f"(without: {mean(m, 0):.2f} / {mean(m, 1):.2f})")
    for label in [k for k in rows if k.startswith("classical")]:
        c = rows[label]
        both = sum(mr[n][0] < c[n][0] and mr[n][1] < c[n][1] for n in done if c.get(n))
        r_only = sum(mr[n][1] < c[n][1] for n in done if c.get(n))
        print(f"below {label} in both: {both} / {len(done)}; in r_err: {r_only}")
    f_done = [n for n in done if fr.get(n)]
    print(f"meta + refinement{suffix} <= 0.7x frozen + refinement{frozen} t_err: "
          f"{sum(mr[n][0] <= 0.7 * fr[n][0] for n in f_done)} / {len(f_done)}; "
          f"<= 0.7x frozen (unrefined): {sum(mr[n][0] <= 0.7 * rows['frozen'][n][0] for n in done)} / {len(done)}")
    better = sum(mr[n][0] < m[n][0] for n in done), sum(mr[n][1] < m[n][1] for n in done)
    print(f"refinement{suffix} better than without (meta online): t_err {better[0]} / {len(done)}, "
          f"r_err {better[1]} / {len(done)}")


SHIPPED_ROWS = (("learned, frozen", "frozen", "learned, frozen"),
                ("learned, naive online", "naive", "learned, naive online"),
                ("learned, meta online", "meta", "learned, meta online"))


def shipped() -> None:
    """Issue 12's table per sequence for the shipped model (module doc, `--shipped`): the driving
    rows from `OFFLINE` (`SHIPPED`), the indoor ones from `refine_variants/<mode>_<INDOOR[mode]>_room_fr2desk_00_metrics.json`."""
    indoor = _summary(BASE / "vo_quality.json").get
    offline = _offline()[SHIPPED]
    for seq in SEQS:
        base = _summary(BASE / ("vo_quality.json" if seq == "09" else f"vo_quality_seq{seq}.json"))
        for p in PRESETS:
            name, stem = f"town_{p}/{seq}", f"town_{p}_{seq}"
            meta = json.loads((VARIANTS / f"far_weight3_{stem}_metrics.json").read_text())  # same segments
            lengths = " and ".join(f"{x:.1f}" for x in meta["eval"]["lengths"])
            print(f"\n**{name}** (600 frames at 64x192; segments {lengths} m)\n")
            print("| row | t_err % | r_err deg/100 m | depth abs rel |\n|---|---|---|---|")
            for label in [k for k in base if k.startswith("classical")]:
                t = base[label][name]
                print(f"| {label} | {t['t_err']['mean']:.2f} | {t['r_err']['mean']:.2f} | n/a |")
            frozen = None
            for label, mode, depth_of in SHIPPED_ROWS:
                d = offline.get(mode, {}).get(name)
                if d is None:
                    print(f"| {label} | - | - | - |")
                    continue
                frozen = d["t_err"] if mode == "frozen" else frozen
                ratio = f" ({d['t_err'] / frozen:.2f}x frozen)" if frozen and mode != "frozen" else ""
                # the run's own depth where the row records it (the anchor changes the updates'
                # depth), else that of the unrefined run of the same mode
                depth = d["abs_rel"] if "abs_rel" in d else base[depth_of][name]["abs_rel"]["mean"]
                print(f"| {label} | {d['t_err']:.2f}{ratio} | {d['r_err']:.2f} | {depth:.3f} |")
    print("\n**room_fr2desk/00** (TUM layout, 300 frames rendered at 96x128; RPE over 1 s)\n")
    print("| row | RPE m/s | ATE m | depth abs rel |\n|---|---|---|---|")
    for label in ("classical (KLT + E), 64x192", "classical (KLT + E), 128x416"):
        t = indoor(label)["room_fr2desk/00"]
        print(f"| {label} | {t['rpe_trans_rmse']['mean']:.4f} | {t['ate_rmse']['mean']:.3f} | n/a |")
    for label, mode, depth_of in SHIPPED_ROWS:
        m = VARIANTS / f"{mode}_{INDOOR[mode]}_room_fr2desk_00_metrics.json"
        if m.exists():
            d = json.loads(m.read_text())
            depth = d["depth"]["errors"]["abs_rel"] if "depth" in d else indoor(depth_of)["room_fr2desk/00"]["abs_rel"]["mean"]
            print(f"| {label} | {d['rpe_trans_rmse']:.4f} | {d['ate_rmse']:.3f} | {depth:.3f} |")


if __name__ == "__main__":
    shipped() if "--shipped" in sys.argv[1:] else main()
