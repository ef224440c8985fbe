"""`jaxvo demo`: the paper's main claim in miniature, on a CPU, in minutes.

1. obtains a pretrained model: the one shipped with jaxvo (`jaxvo/pretrained/`, made by
   `jaxvo pretrain` on the synthetic source domain `town_sunny`; see `jaxvo/pretrained/README.md`
   for its command and config), a checkpoint given with `--ckpt`, or, with `--pretrain`, one
   pretrained here from scratch with the shipped model's config;
2. renders unseen target-domain sequences (default `town_fog` 09 and 10: new streets, fog,
   overcast light, more noise), cached after the first run;
3. runs online adaptation with `none` (frozen), `naive` (Eq. 2) and `meta` (Eq. 3) on each,
   writing the trajectories in KITTI and TUM formats as they are estimated;
   and the classical baseline (`jaxvo baseline`: KLT + essential matrix) on the same images, or
   on the same sequences rendered at `--baseline-size`;
4. prints the table of t_err / r_err and depth abs rel per mode (KITTI protocol, named
   alignment; depth against the renderer's true depth, median scaling) and writes it as
   JSON and Markdown, with a trajectory plot of the rows against ground truth.
"""

from __future__ import annotations

import time
from importlib import resources
from pathlib import Path

from jaxvo.modes import ONLINE_MODES as MODES
from jaxvo.modes import meta_gradient

SHIPPED = "mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online-town_sunny.npz"  # jaxvo/pretrained/<SHIPPED>


def shipped_model() -> Path:
    """Path of the pretrained model shipped in the package."""
    return Path(str(resources.files("jaxvo") / "pretrained" / SHIPPED))


def shipped_config():
    """The config the shipped model was pretrained with (its recipe, data and steps)."""
    from jaxvo import model_io

    return model_io.load(shipped_model()).cfg


def _pretrain_here(cfg, out: Path, progress: bool) -> Path:
    """Pretrains `cfg` on its `data` from scratch into `out/pretrain`.

    A recipe that starts from another model (`train.init`, a fine-tune) is pretrained from
    scratch too: first the recipe of the model it starts from, read from that model's record,
    into `out/init/pretrain` (and so on down the chain), then `cfg` starting from that run.
    """
    from jaxvo import model_io
    from jaxvo.config import override
    from jaxvo.train import pretrain

    if cfg.train.init:
        base = model_io.load(cfg.train.init).cfg
        print(f"      {cfg.name} starts from {cfg.train.init}: pretraining its recipe ({base.name}) first, "
              f"{base.train.steps} steps")
        cfg = override(cfg, [f"train.init={_pretrain_here(base, out / 'init', progress)}"])
    run = out / "pretrain"
    pretrain.pretrain(cfg, run, progress=progress)
    return run


def run_demo(out: Path, *, ckpt: str | Path | None = None, pretrain: bool = False, target: str = "town_fog",
             seqs: tuple[str, ...] = ("09", "10"), frames: int = 400, first_order: bool | None = None,
             baseline: bool = True, baseline_size: tuple[int, int] | None = None, progress: bool = True) -> dict:
    """Runs the demo into `out`; returns `{'summary', 'records', 'table', 'plot'}`.

    Args:
        out: output directory.
        ckpt: a run directory or `.npz` model (default: the shipped model).
        pretrain: pretrain the shipped model's config here instead (its time: jaxvo/pretrained/README.md).
        target: synthetic target preset (KITTI layout).
        seqs: its sequence ids (unseen in pretraining: 00-08 are the source ids).
        frames: frames per target sequence.
        first_order: the meta row's meta-gradient (None: the model's `meta.first_order`).
        baseline: add the classical baseline's row.
        baseline_size: (H, W) px to render the targets at for the baseline (default: the model's
            images, so every row sees the same frames).
        progress: progress bars.
    """
    from jaxvo import model_io
    from jaxvo.run import compare

    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if pretrain:
        cfg = shipped_config()
        print(f"[1/4] pretraining the shipped model's config ({cfg.name}) from scratch on "
              f"{cfg.data.source} {','.join(cfg.data.source_seqs)}: {cfg.train.steps} steps, {cfg.train.objective} objective")
        ckpt = _pretrain_here(cfg, out, progress)
    else:
        ckpt = Path(ckpt) if ckpt is not None else shipped_model()
        print(f"[1/4] pretrained model: {ckpt}")
    pre = model_io.load(ckpt)
    m = pre.cfg.model
    print(f"      config {pre.cfg.name}: {m.height}x{m.width}, N = {m.window_len}, step {pre.step}, "
          f"pretrained {pre.cfg.train.objective}"
          f"{' (first-order)' if pre.cfg.train.objective == 'meta' and pre.cfg.meta.first_order else ''}")

    size = (m.height, m.width)
    targets = [compare.Target(target, s, frames, size) for s in seqs]
    print(f"[2/4] unseen target sequences: {', '.join(t.name for t in targets)}, {frames} frames at {m.height}x{m.width}")
    for t in targets:
        t.open(progress=progress)

    fo = pre.cfg.meta.first_order if first_order is None else first_order
    labels = {"none": "frozen (none)", "naive": "naive online (Eq. 2)",
              "meta": f"meta online (Eq. 3, {meta_gradient(fo)})"}
    rows = [compare.Row(labels[mode], lambda seed: ckpt, mode, first_order=first_order if mode == "meta" else None,
                        columns=(("online", mode),)) for mode in MODES]
    if baseline:
        h, w = baseline_size or size
        rows.append(compare.baseline_row(f"classical (KLT + E, {h}x{w})", size=baseline_size,
                                         columns=(("online", "-"),)))
    print(f"[3/4] online adaptation: {', '.join(MODES)} (each step compiles once, then runs per frame)"
          + (f"; classical baseline at {h}x{w}" if baseline else ""))
    records = compare.run_rows(rows, targets, [0], out / "runs", progress=progress)

    print("[4/4] results")
    summary = compare.summarise(rows, records)
    table = compare.markdown(summary)
    wall = time.perf_counter() - t0
    jpath, mpath = compare.write_tables(
        out, "demo", f"jaxvo demo: {target} {', '.join(seqs)} (unseen), model {Path(ckpt).name}", summary, records,
        configs={"model": compare_config(pre.cfg)}, seeds=[0], wall_s=wall,
        notes="One pretrained model (seed 0); see experiments/ for the tables over several seeds.")
    plot = compare.plot_rows(out / "trajectories.png", rows, records, targets[0], 0,
                             title=f"jaxvo demo: {targets[0].name}, unseen (scale-aligned)")
    print(table)
    align = next((r["align"] for r in records if r.get("align")), "scale")
    print(f"t_err in %, r_err in deg/100 m, trajectories aligned by '{align}' (monocular scale); "
          f"protocol: {records[0].get('protocol')}")
    if any("abs_rel" in r for r in records):
        print("depth abs rel: each frame's depth against the renderer's true depth, per-image median "
              "scaling (monodepth2's protocol, 1e-3..80 m), averaged over frames")
    print(f"wrote {mpath}, {jpath}, {plot} and the trajectories under {out / 'runs'} ({wall / 60:.1f} min)")
    return {"summary": summary, "records": records, "table": mpath, "plot": plot}


def compare_config(cfg) -> dict:
    """The config record of a model (for the results' provenance)."""
    from jaxvo.config import to_dict

    return {"name": cfg.name, **to_dict(cfg)}
