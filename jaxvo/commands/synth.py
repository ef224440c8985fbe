"""`jaxvo synth`: render synthetic sequences in the KITTI or TUM layout (or into the cache)."""

from __future__ import annotations

import argparse
import time


def _size(text: str) -> tuple[int, int]:
    try:
        h, w = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected HxW like 128x416, got {text!r}") from None
    return h, w


def _seqs(values: list[str] | None) -> list[str] | None:
    """'00', '00,01' and '00-08' forms, repeatable."""
    if not values:
        return None
    out = []
    for v in values:
        for part in v.split(","):
            if "-" in part:
                a, b = part.split("-", 1)
                out += [f"{i:02d}" for i in range(int(a), int(b) + 1)]
            elif part:
                out.append(part)
    return out


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "synth",
        help="render a synthetic sequence in KITTI or TUM layout",
        description="Render deterministic synthetic sequences (images, exact depth and poses) in the KITTI odometry or TUM RGB-D layout.",
    )
    p.add_argument("--preset", help="preset name (see --list-presets)")
    p.add_argument("--out", help="dataset root to write into; without it, render into the cache ($JAXVO_CACHE) and print its path")
    p.add_argument("--seq", action="append", metavar="ID", help="sequence id(s): 00, 00,01 or 00-08; repeatable (default: the preset's)")
    p.add_argument("--frames", type=int, help="frames per sequence (default: the preset's)")
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument("--size", type=_size, metavar="HxW", help="image size (default: the preset's, e.g. 128x416)")
    p.add_argument("--workers", type=int, help="render processes (default: all cores)")
    p.add_argument("--force", action="store_true", help="overwrite existing sequences under --out")
    p.add_argument("--list-presets", action="store_true", help="list the presets and exit")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def run(args) -> int:
    from jaxvo.data import synth
    from jaxvo.runtime import UserError

    if args.list_presets:
        for p in synth.PRESETS.values():
            print(f"{p.name:15s} {p.layout:5s} {p.size[0]}x{p.size[1]} {p.frames:4d} frames  seqs {p.seqs[0]}-{p.seqs[-1]}  {p.description}")
        return 0
    if not args.preset:
        raise UserError("--preset is required (see --list-presets)")
    preset = synth.get_preset(args.preset)
    seqs = _seqs(args.seq) or list(preset.seqs)
    common = dict(frames=args.frames, size=args.size, seed=args.seed, workers=args.workers, progress=not args.quiet)
    t0 = time.perf_counter()
    if args.out is None:
        root = synth.ensure_dataset(preset.name, seqs=seqs, **common)
        print(root)
    else:
        for s in seqs:
            d = synth.write_sequence(preset, args.out, s, overwrite=args.force, **common)
            print(d)
    if not args.quiet:
        print(f"jaxvo synth: {len(seqs)} sequence(s) of {preset.name} in {time.perf_counter() - t0:.1f} s")
    return 0
