"""`jaxvo baseline`: classical monocular VO (KLT + essential matrix) over a sequence (docs/baseline.md).

Thin: parses flags, opens the sequence like `jaxvo adapt`, calls
`jaxvo.classical.run_baseline`, prints a summary or the metrics JSON. No JAX unless the
sequence has ground truth (its evaluation is `jaxvo adapt`'s, in `jaxvo.meta.online`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from jaxvo.commands.adapt import _intrinsics, report  # argparse/re only: `--help` stays fast

ESTIMATORS = ("magsac", "ransac", "lmeds")  # jaxvo.classical.two_view.ESTIMATORS' keys


def _size(values: list[str]) -> tuple[int, int]:
    """`["H", "W"]` (`--size H W`) or `["HxW"]` (`jaxvo demo --baseline-size HxW`), px -> (H, W)."""
    parts = values[0].lower().split("x") if len(values) == 1 else values
    try:
        h, w = (int(v) for v in parts)
    except ValueError:
        raise ValueError(f"--size {' '.join(values)}: expected H W (or HxW) in px") from None
    if min(h, w) < 16:
        raise ValueError(f"--size {' '.join(values)}: at least 16x16 px")
    return h, w


def register(subparsers) -> None:
    """Adds the `baseline` subparser; it sets `func=run`."""
    p = subparsers.add_parser(
        "baseline",
        help="classical monocular VO (KLT + essential matrix) on a sequence",
        description="Run classical two-view monocular VO over a sequence: KLT tracks "
        "(re-detected when they thin out), cv2.findEssentialMat with RANSAC and cv2.recoverPose, "
        "unit-length steps (the evaluation's scale alignment sets the scale). Writes "
        "poses_kitti.txt, poses_tum.txt, metrics.json, trajectory.png and (with ground truth) "
        "errors.png like `jaxvo adapt`.",
    )
    p.add_argument("--seq", required=True,
                   help="KITTI sequence directory or id (with --data), TUM sequence directory, "
                   "image folder or video file")
    p.add_argument("--data", default=None, metavar="ROOT", help="dataset root for sequence ids")
    p.add_argument("--out", type=Path, default=None, metavar="OUT_DIR",
                   help="output directory (default out/baseline/<sequence name>)")
    p.add_argument("--intrinsics", default=None, metavar="FX,FY,CX,CY|FILE",
                   help="camera intrinsics in px at the native image size (folders, videos; an "
                   "override for KITTI/TUM)")
    p.add_argument("--camera", choices=("fr1", "fr2", "fr3"), default=None,
                   help="TUM camera defaults (default: from the sequence name)")
    p.add_argument("--size", nargs=2, default=None, metavar=("H", "W"),
                   help="process at this size in px (default: the native resolution)")
    p.add_argument("--features", type=int, default=1000, help="corners detected at most (default 1000)")
    p.add_argument("--redetect-below", type=int, default=None, metavar="N",
                   help="re-detect corners when fewer tracks are alive (default: features / 3)")
    p.add_argument("--estimator", choices=ESTIMATORS, default="magsac",
                   help="robust estimator of cv2.findEssentialMat: magsac (MAGSAC++, cv2.USAC_MAGSAC; "
                   "default), ransac (cv2.RANSAC) or lmeds")
    p.add_argument("--ransac-px", type=float, default=0.5,
                   help="RANSAC threshold, px from the epipolar line at the processing size (default 0.5)")
    p.add_argument("--min-inliers", type=int, default=8,
                   help="fewer recoverPose inliers fail the frame (default 8)")
    p.add_argument("--json", action="store_true", help="print metrics.json's object on stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs `jaxvo baseline`; returns the exit code."""
    import dataclasses

    from jaxvo.classical import BaselineConfig, TrackConfig, run_baseline
    from jaxvo.data import open_sequence

    if args.features < 8:
        raise ValueError(f"--features {args.features}: at least 8")
    if args.ransac_px <= 0:
        raise ValueError(f"--ransac-px {args.ransac_px}: must be positive")
    redetect = max(8, args.features // 3) if args.redetect_below is None else args.redetect_below
    klt = dataclasses.replace(TrackConfig(), features=args.features, redetect_below=redetect)
    cfg = BaselineConfig(size=None if args.size is None else _size(args.size), klt=klt,
                         estimator=args.estimator, ransac_px=args.ransac_px, min_inliers=args.min_inliers)
    seq = open_sequence(args.seq, data_root=args.data, intrinsics=_intrinsics(args.intrinsics),
                        camera=args.camera)
    out = args.out or Path("out/baseline") / seq.name
    metrics = run_baseline(seq, cfg, out_dir=out, progress=not args.no_progress)
    report(seq, out, metrics, _summary(metrics, out), title=f"{seq.name}: jaxvo baseline ({args.estimator})",
           as_json=args.json)
    return 0


def _summary(m: dict, out: Path) -> str:
    """A few human-readable lines of the metrics."""
    h, w = m["size"]
    failed = ", ".join(f"{k} {v}" for k, v in m["failures"].items() if v) or "none"
    lines = [f"baseline : {m['sequence']} ({m['kind']}), {m['frames']} frames at {h}x{w} ({m['resolution']}), {m['method']} ({m['estimator']}, {m['ransac_px']:g} px)",
             f"speed    : {m['fps']:.1f} fps ({m['step_ms']:.1f} ms/frame)",
             f"tracks   : {m['tracks_mean']:.0f} per frame, {m['inliers_mean']:.0f} inliers",
             f"failed   : {m['failed_frames']} frames ({failed}), each repeats the last motion"]
    if "eval" in m:
        from jaxvo.eval import summary_line

        lines.append(f"eval     : {summary_line(m['eval'])}")
    elif m.get("eval_error"):
        lines.append(f"eval     : not evaluated: {m['eval_error']}")
    lines.append(f"wrote    : {out}/poses_kitti.txt, poses_tum.txt, metrics.json")
    return "\n".join(lines)
