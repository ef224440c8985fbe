"""`jaxvo pretrain`: meta-pretrain the VO network on the source domain (docs/pretrain.md).

Thin: builds the config from `--config` and `--set`, then calls `jaxvo.train.pretrain.pretrain`.
"""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    """Adds the `pretrain` subparser; it sets `func=run`."""
    p = subparsers.add_parser(
        "pretrain",
        help="meta-pretrain the VO network",
        description="Pretrain the VO network with the online meta-objective (Eq. 3, exact or "
        "first-order) or the standard self-supervised loss, collecting the source feature "
        "statistics. An existing run directory resumes from its latest checkpoint.",
    )
    p.add_argument("--config", default="tiny", metavar="configs/NAME.py|paper|cpu|tiny",
                   help="config file or preset (default: tiny)")
    p.add_argument("--data", default=None, metavar="DIR",
                   help="KITTI odometry root (default: the synthetic source domain town_sunny, "
                   "rendered and cached on first use)")
    p.add_argument("--seqs", default=None, metavar="00,01,...",
                   help="source sequences (default 00-08; tiny: 00,01)")
    p.add_argument("--out", default=None, metavar="RUN_DIR", help="run directory (default: runs/CONFIG_NAME)")
    p.add_argument("--steps", type=int, default=None, metavar="N", help="total steps (overrides train.steps)")
    p.add_argument("--init", default=None, metavar="FILE.npz|RUN_DIR",
                   help="start a fresh run from this model's weights (train.init; e.g. fine-tune the "
                   "shipped model at another resolution)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="key=value",
                   help="config override, e.g. --set train.objective=naive (repeatable)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs `jaxvo pretrain`; returns the exit code."""
    from jaxvo.config import load_config, override
    from jaxvo.train.pretrain import pretrain

    cfg = load_config(args.config)
    overrides = list(args.overrides) + ([f"train.steps={args.steps}"] if args.steps is not None else [])
    overrides += [f"train.init={args.init}"] if args.init is not None else []
    cfg = override(cfg, overrides)
    if cfg.train.steps < 0:
        raise ValueError(f"--steps {cfg.train.steps}: must be >= 0")
    seqs = [s.strip() for s in args.seqs.split(",") if s.strip()] if args.seqs else None
    out = args.out or f"runs/{cfg.name}"
    state = pretrain(cfg, out, data_root=args.data, seqs=seqs, progress=not args.no_progress)
    print(f"jaxvo pretrain: {out}: step {int(state.step)} of {cfg.train.steps} "
          f"({cfg.train.objective}{', first-order' if cfg.train.objective == 'meta' and cfg.meta.first_order else ''})")
    return 0
