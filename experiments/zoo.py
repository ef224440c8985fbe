"""The pretrained models of the miniature experiments, and the command that trains them.

Each model is a base config (`mini` by default: configs/mini.py; `--config paper` for the
paper's settings on a GPU) plus overrides, pretrained on a synthetic source domain (sequences
00-08, `data.source_frames` frames each at the model's size: 200 for `mini`, the preset's 500 for `paper`) into
`experiments/runs/<model>-s<seed>/` (`runs/<config>/...` for other bases) with `train.seed = seed`. Runs resume, and the ones that
share a network compile once (one process).

    python experiments/zoo.py --models meta,standard --seeds 0,1,2
    python experiments/zoo.py --models meta --seeds 0 --config configs/mini_batch8_wide_jitter.py --export jaxvo/pretrained/mini_batch8_wide_jitter-town_sunny.npz
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

RUNS = Path(__file__).resolve().parent / "runs"

# name -> (source preset, config overrides). Feature alignment is a run-time switch
# (pretraining always uses plain LN and collects F_s), so "no FA" rows reuse these models.
MODELS: dict[str, tuple[str, tuple[str, ...]]] = {
    "meta": ("town_sunny", ()),
    "standard": ("town_sunny", ("train.objective=naive",)),
    "meta_nolstm": ("town_sunny", ("model.conv_lstm=False",)),
    "meta_virtual": ("virtual_flat", ()),
    "meta_n5": ("town_sunny", ("model.window_len=5",)),
    "meta_exact": ("town_sunny", ("meta.first_order=False",)),
    # Fidelity ablations (docs/fidelity.md): D_i, D_{i+1} as sliding windows (stride 1) instead
    # of disjoint pairs; AdamW-style decoupled weight decay instead of the paper's coupled L2.
    "meta_sliding": ("town_sunny", ("train.stride=1",)),
    # The paper's smoothness weight 0.5 (mini uses monodepth2's 1e-3): on mean-normalised
    # disparity it flattens the depth to a constant (docs/fidelity.md); with AdamW-style
    # decoupled decay the collapse comes later.
    "meta_flat": ("town_sunny", ("loss.lambda_r=0.5",)),
    "standard_flat": ("town_sunny", ("train.objective=naive", "loss.lambda_r=0.5")),
    "meta_decoupled": ("town_sunny", ("train.weight_decay_mode=decoupled", "loss.lambda_r=0.5")),
}


def model_config(name: str, seed: int, base: str = "mini"):
    """`(cfg, source preset)` of a zoo model built on the `base` config (mini, cpu, paper, a file)."""
    from jaxvo.config import load_config, override

    if name not in MODELS:
        raise ValueError(f"model {name!r}: expected one of {', '.join(MODELS)}")
    source, overrides = MODELS[name]
    return override(load_config(base), list(overrides) + [f"train.seed={seed}"]), source


def run_dir(name: str, seed: int, base: str = "mini") -> Path:
    """`runs/<model>-s<seed>` for the mini config, `runs/<base>/<model>-s<seed>` otherwise."""
    return (RUNS if base == "mini" else RUNS / Path(base).stem) / f"{name}-s{seed}"


def pretrain_model(name: str, seed: int, *, base: str = "mini", progress: bool = True) -> Path:
    """Pretrains (or resumes, or finds finished) one zoo model; returns its run directory."""
    from jaxvo.data.synth import ensure_dataset
    from jaxvo.train.pretrain import pretrain

    cfg, source = model_config(name, seed, base)
    d, size = cfg.data, (cfg.model.height, cfg.model.width)
    root = ensure_dataset(source, seqs=d.source_seqs, frames=d.source_frames or None, size=size, seed=d.seed,
                          progress=progress)
    out = run_dir(name, seed, base)
    t0 = time.perf_counter()
    pretrain(cfg, out, data_root=root, seqs=list(d.source_seqs), progress=progress)
    print(f"zoo: {name} seed {seed}: {out} ({time.perf_counter() - t0:.0f} s)", flush=True)
    return out


def export_model(name: str, seed: int, dest, base: str = "mini") -> Path:
    """Writes a finished zoo model as one `.npz` (what `jaxvo demo` ships; see jaxvo/model_io.py)."""
    from jaxvo import model_io, records

    run = run_dir(name, seed, base)
    return model_io.save(dest, model_io.load(run), records.read_record(run))


def main() -> None:
    from jaxvo.runtime import enable_compilation_cache

    enable_compilation_cache()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", default=",".join(MODELS), help="comma-separated model names")
    parser.add_argument("--seeds", default="0", help="comma-separated pretraining seeds")
    parser.add_argument("--config", default="mini", help="base config: mini (default), cpu, paper (a GPU job) or a file")
    parser.add_argument("--export", default=None, metavar="FILE.npz",
                        help="export the (single) model and seed given to FILE.npz instead of training")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args()
    if args.export:
        print(export_model(args.models, int(args.seeds), args.export, args.config))
        return
    for seed in (int(s) for s in args.seeds.split(",")):
        for name in args.models.split(","):
            pretrain_model(name.strip(), seed, base=args.config, progress=not args.no_progress)


if __name__ == "__main__":
    main()
