"""`jaxvo demo`: the README's main job (see jaxvo/run/demo.py)."""

from __future__ import annotations

from pathlib import Path

from jaxvo.modes import add_meta_gradient_flags


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "demo", help="frozen vs naive vs meta online adaptation on an unseen synthetic domain",
        description="Run the shipped pretrained model (or --ckpt, or one pretrained here with "
        "--pretrain) on unseen target-domain sequences with online adaptation none, naive and "
        "meta; print and write the t_err / r_err table and a trajectory plot.")
    p.add_argument("--out", type=Path, default=Path("out/demo"), help="output directory (default out/demo)")
    p.add_argument("--ckpt", default=None, metavar="RUN_DIR|FILE.npz", help="pretrained model (default: the shipped one)")
    p.add_argument("--pretrain", action="store_true", help="pretrain the shipped model's config here first, from scratch (its wall time: jaxvo/pretrained/README.md)")
    p.add_argument("--target", default="town_fog", help="synthetic target preset, KITTI layout (default town_fog)")
    p.add_argument("--seqs", default="09,10", help="target sequence ids (default 09,10; 00-08 are the source's)")
    p.add_argument("--frames", type=int, default=400, help="frames per target sequence (default 400)")
    add_meta_gradient_flags(p, "the meta row")
    p.add_argument("--no-baseline", action="store_true", help="no classical baseline row")
    p.add_argument("--baseline-size", default=None, metavar="HxW",
                   help="render the targets at this size for the classical row (default: the model's images)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def run(args) -> int:
    from jaxvo.run.demo import run_demo

    if args.frames < 20:
        raise ValueError(f"--frames {args.frames}: the demo needs at least 20 frames")
    if args.ckpt is not None and args.pretrain:
        raise ValueError("--ckpt and --pretrain: give one or the other")
    from jaxvo.data.synth import presets

    if presets.get(args.target).layout != "kitti":
        raise ValueError(f"--target {args.target}: the demo evaluates KITTI-layout presets (e.g. town_fog, town_dusk, town_photo)")
    seqs = tuple(s.strip() for s in args.seqs.split(",") if s.strip())
    size = None
    if args.baseline_size is not None:
        from jaxvo.commands.baseline import _size

        size = _size([args.baseline_size])
    run_demo(args.out, ckpt=args.ckpt, pretrain=args.pretrain, target=args.target, seqs=seqs, frames=args.frames,
             first_order=args.first_order, baseline=not args.no_baseline, baseline_size=size,
             progress=not args.no_progress)
    return 0
