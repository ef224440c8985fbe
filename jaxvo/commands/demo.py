"""`jaxvo demo`: the README's main job (see jaxvo/demo.py)."""

from __future__ import annotations

from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="run the pipeline on a synthetic unseen-domain sequence")
    p.add_argument("--out", type=Path, default=Path("out/demo"), help="output directory (default out/demo)")
    p.add_argument("--config", default="cpu", help="model config: paper, cpu, tiny or a configs/*.py file")
    p.add_argument("--frames", type=int, default=120, help="frames of the target sequence (default 120)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=run)


def run(args) -> int:
    from jaxvo.demo import run_demo

    if args.frames < 10:
        raise ValueError(f"--frames {args.frames}: the demo needs at least 10 frames")
    run_demo(args.out, config_name=args.config, frames=args.frames, seed=args.seed)
    return 0
