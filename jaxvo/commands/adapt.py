"""`jaxvo adapt`: run a pretrained model over a sequence while it adapts online (docs/adapt.md).

Thin: parses flags, opens the sequence and the checkpoint, calls
`jaxvo.meta.online.adapt_sequence`, prints a summary or the metrics JSON.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

MODES = ("none", "naive", "meta")  # jaxvo.meta.online.MODES, repeated so --help does not import JAX
_FOUR_NUMBERS = re.compile(r"^\s*[-+.\deE]+\s*(,\s*[-+.\deE]+\s*){3}$")


def _intrinsics(text: str | None):
    """`fx,fy,cx,cy` (px) -> a 4-tuple; anything else is an intrinsics file path."""
    if text is None:
        return None
    if _FOUR_NUMBERS.match(text):
        try:
            return tuple(float(v) for v in text.split(","))
        except ValueError:
            raise ValueError(f"--intrinsics {text!r}: expected fx,fy,cx,cy in px or a file") from None
    if not Path(text).is_file():
        raise FileNotFoundError(2, "--intrinsics: expected fx,fy,cx,cy in px or an intrinsics file", text)
    return text


def register(subparsers) -> None:
    """Adds the `adapt` subparser; it sets `func=run`."""
    p = subparsers.add_parser(
        "adapt",
        help="run a model on a sequence while it adapts online",
        description="Run a pretrained VO model over a sequence, frame by frame, while it adapts "
        "itself without labels: frozen (none), naive online learning (Eq. 2) or online "
        "meta-learning (Eq. 3). Writes poses_kitti.txt, poses_tum.txt, metrics.json, "
        "trajectory.png and (with ground truth) errors.png.",
    )
    p.add_argument("--seq", required=True,
                   help="KITTI sequence directory or id (with --data), TUM sequence directory, "
                   "image folder or video file")
    p.add_argument("--data", default=None, metavar="ROOT", help="dataset root for sequence ids")
    p.add_argument("--ckpt", required=True, metavar="RUN_DIR|FILE.npz",
                   help="run directory of `jaxvo pretrain`, or an exported .npz model (e.g. the shipped jaxvo/pretrained/*.npz)")
    p.add_argument("--online", choices=MODES, default=None,
                   help="none (frozen), naive (Eq. 2) or meta (Eq. 3; default: the run's adapt.online)")
    p.add_argument("--meta-grad", choices=("exact", "first-order"), default=None,
                   help="meta-gradient of --online meta (default: the run's meta.first_order)")
    p.add_argument("--out", type=Path, default=None, metavar="OUT_DIR",
                   help="output directory (default out/adapt/<sequence name>)")
    p.add_argument("--intrinsics", default=None, metavar="FX,FY,CX,CY|FILE",
                   help="camera intrinsics in px at the native image size (folders, videos; an "
                   "override for KITTI/TUM)")
    p.add_argument("--camera", choices=("fr1", "fr2", "fr3"), default=None,
                   help="TUM camera defaults (default: from the sequence name)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override adapt.* or meta.* settings, e.g. --set adapt.lr=5e-5 --set adapt.stride=2")
    p.add_argument("--json", action="store_true", help="print metrics.json's object on stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs `jaxvo adapt`; returns the exit code."""
    from jaxvo.cli import UserError
    from jaxvo.config import override
    from jaxvo.data import open_sequence
    from jaxvo.eval import to_json
    from jaxvo.meta.online import adapt_sequence
    from jaxvo.train.checkpoint import load_pretrained

    for item in args.set:
        if not item.split("=", 1)[0].strip().startswith(("adapt.", "meta.")):
            raise UserError(f"--set {item!r}: only adapt.* and meta.* may change at run time "
                            "(the network is fixed by the checkpoint)")
    seq = open_sequence(args.seq, data_root=args.data, intrinsics=_intrinsics(args.intrinsics),
                        camera=args.camera)
    pre = load_pretrained(args.ckpt)
    cfg = override(pre.cfg, args.set)
    online = args.online or cfg.adapt.online
    if args.meta_grad is not None and online != "meta":
        raise UserError(f"--meta-grad applies to --online meta only (got --online {online})")
    first_order = None if args.meta_grad is None else args.meta_grad == "first-order"
    out = args.out or Path("out/adapt") / seq.name
    metrics = adapt_sequence(seq, cfg, pre.graphdef, pre.params, pre.source_stats, online=online,
                             first_order=first_order, out_dir=out, progress=not args.no_progress,
                             info={"ckpt": str(args.ckpt), "ckpt_step": pre.step})
    pictures_line = pictures(seq, out, metrics, title=f"{seq.name}: jaxvo adapt, online {online}")
    if args.json:
        print(to_json(metrics))
        print(pictures_line, file=sys.stderr)
    else:
        print(_summary(metrics, out))
        print(pictures_line)
    return 0


def pictures(seq, out: Path, metrics: dict, *, title: str | None = None) -> str:
    """Draws `trajectory.png` and `errors.png` of a finished run into `out` (docs/adapt.md).

    Reads the estimate back from the run's `poses_tum.txt` (TUM sequences, by stamp) or
    `poses_kitti.txt` (all others, by index) and uses `metrics["eval"]` for the errors. Never
    raises: poses and metrics.json are already written, so a failure only prints a warning.

    Returns:
      The log line naming what was drawn (or why not).
    """
    try:
        import numpy as np

        from jaxvo.eval import Trajectory, read_kitti, read_tum
        from jaxvo.eval.plots import run_pictures

        fmt = "tum" if seq.kind == "tum" else "kitti"
        est = read_tum(out / "poses_tum.txt") if fmt == "tum" else read_kitti(out / "poses_kitti.txt")
        gt = None
        if seq.gt_poses is not None:
            gt = Trajectory(np.asarray(seq.gt_poses, np.float64),
                            np.asarray(seq.stamps, np.float64) if fmt == "tum" else None)
        drawn = run_pictures(out, gt, est, metrics.get("eval"), fmt, title=title)
    except Exception as e:  # noqa: BLE001 - a picture must never cost the run its results
        print(f"warning: pictures not drawn ({type(e).__name__}: {e}); poses and metrics.json "
              "are written", file=sys.stderr)
        return "pictures : not drawn (see the warning)"
    names = ", ".join(str(p) for p in (drawn["trajectory"], drawn["errors"]) if p)
    return f"pictures : {names}" + (f" ({drawn['note']})" if drawn["note"] else "")


def _summary(m: dict, out: Path) -> str:
    """A few human-readable lines of the metrics."""
    mode = m["online"] + (f" ({m['meta_grad']})" if m["meta_grad"] else "")
    lines = [f"adapt    : {m['sequence']} ({m['kind']}), {m['frames']} frames, online {mode}",
             f"speed    : {m['fps']:.2f} fps ({m['step_ms']:.1f} ms/step, compile {m['compile_s']:.1f} s)",
             f"skipped  : {m['nonfinite_skips']} non-finite updates, {m['nonfinite_poses']} non-finite poses"]
    if "eval" in m:
        from jaxvo.eval import summary_line

        lines.append(f"eval     : {summary_line(m['eval'])}")
    lines.append(f"wrote    : {out}/poses_kitti.txt, poses_tum.txt, metrics.json")
    return "\n".join(lines)
