"""`jaxvo eval`: evaluate a trajectory file against ground truth (KITTI devkit / TUM RGB-D), or
a directory of depth maps against ground-truth depth (`--depth-gt`, `--depth-est`).

Thin: parses flags, reads the files, calls `jaxvo.eval.evaluate` (trajectories) or
`jaxvo.eval.depth.evaluate_depth_dirs` (depth), prints a table or JSON and optionally writes a
plot. Protocols and fields: docs/eval.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

from jaxvo.eval.trajectory import ALIGN_MODES  # NumPy only: `jaxvo eval --help` stays fast

DEPTH_FORMATS = ("kitti", "tum")  # jaxvo.eval.depth.DEPTH_SCALE's keys
SCALINGS = ("median", "global", "none")  # jaxvo.eval.depth.SCALINGS


def _lengths(text: str) -> tuple[float, ...]:
    """Parses `--lengths 100,200,...` (m)."""
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated lengths in m, got {text!r}") from None
    if not values or min(values) <= 0:
        raise argparse.ArgumentTypeError(f"lengths must be positive, got {text!r}")
    return values


def register(subparsers) -> None:
    """Adds the `eval` subparser; it sets `func=run`."""
    p = subparsers.add_parser(
        "eval",
        help="evaluate a trajectory against ground truth",
        description="Evaluate an estimated trajectory against ground truth with the KITTI "
        "devkit segment metric (KITTI files) or TUM RPE/ATE (TUM files), after a named "
        "alignment; or, with --depth-gt and --depth-est, depth maps with the standard depth "
        "errors (abs rel, sq rel, RMSE, RMSE log, delta < 1.25^k).",
    )
    p.add_argument("--gt", help="ground-truth trajectory file")
    p.add_argument("--est", help="estimated trajectory file")
    p.add_argument("--format", choices=("kitti", "tum"), default=None,
                   help="file format (default: detected from the files)")
    p.add_argument("--align", choices=ALIGN_MODES, default=None,
                   help="alignment before the metrics (default: scale, for monocular "
                   "estimates as in the paper; none or 6dof reproduce the benchmarks' tools)")
    p.add_argument("--lengths", type=_lengths, default=None, metavar="L1,L2,...",
                   help="KITTI segment lengths in m (default 100,...,800; others are "
                   "labelled non-standard)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--plot", metavar="PATH.png", default=None,
                   help="write trajectories (and KITTI error-vs-length curves) to a PNG")
    d = p.add_argument_group("depth maps", "evaluate depth instead of a trajectory (docs/eval.md)")
    d.add_argument("--depth-gt", metavar="DIR", help="ground-truth depth PNGs (or .npy), 0 = no depth")
    d.add_argument("--depth-est", metavar="DIR",
                   help="estimated depth, matched by name stem: .npy (m, e.g. from `jaxvo depth`) or PNG")
    d.add_argument("--depth-format", choices=DEPTH_FORMATS, default="kitti",
                   help="PNG convention: kitti (m x 256, default) or tum (m x 5000)")
    d.add_argument("--scale", choices=SCALINGS, default="median",
                   help="median: per-image median scaling (default, SfMLearner/monodepth2); "
                   "global: one median scale for all images; none: metric estimates")
    d.add_argument("--max-depth", type=float, default=None, metavar="M",
                   help="cap on valid depth in m (default 80 for kitti, 10 for tum)")
    d.add_argument("--min-depth", type=float, default=1e-3, metavar="M",
                   help="valid depth is above this, m (default 1e-3)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs `jaxvo eval`; returns the exit code."""
    from jaxvo.runtime import UserError
    from jaxvo.eval import detect_format, evaluate, format_table, read_trajectory, to_json
    from jaxvo.eval.report import align_estimate, summary_line

    if args.depth_gt or args.depth_est:
        return _run_depth(args)
    if not (args.gt and args.est):
        raise UserError("give --gt and --est (trajectories) or --depth-gt and --depth-est (depth maps)")
    args.align = args.align or "scale"
    fmt = args.format
    if fmt is None:
        fmt_gt, fmt_est = detect_format(args.gt), detect_format(args.est)
        if fmt_gt != fmt_est:
            raise UserError(f"{args.gt} looks like {fmt_gt} but {args.est} looks like "
                            f"{fmt_est}; convert one or pass --format")
        fmt = fmt_gt
    if args.lengths is not None and fmt != "kitti":
        raise UserError("--lengths applies to KITTI-format input only")
    # Reader warnings (skipped or repeated TUM lines) are shown like the metric's warnings.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gt, est = read_trajectory(args.gt, fmt), read_trajectory(args.est, fmt)
    result = evaluate(gt, est, fmt=fmt, align=args.align, lengths=args.lengths)

    if args.plot:
        from jaxvo.eval.plots import plot_evaluation

        aligned, _ = align_estimate(gt, est, fmt=fmt, align=args.align)
        name = f"{os.path.basename(args.est)} (align {args.align}, s={result['scale']:.4g})"
        result["plot"] = plot_evaluation(args.plot, gt.poses, {name: aligned},
                                         results={name: result},
                                         title=f"{os.path.basename(args.est)} vs "
                                         f"{os.path.basename(args.gt)}: {summary_line(result)}")

    if args.json:
        print(to_json(result))
    else:
        print(format_table(result))
        if args.plot:
            print(f"plot     : {result['plot']}")
    for w in [str(c.message) for c in caught] + result["warnings"]:
        print(f"jaxvo eval: warning: {w}", file=sys.stderr)
    return 0


def _run_depth(args: argparse.Namespace) -> int:
    """`jaxvo eval --depth-gt DIR --depth-est DIR`; returns the exit code."""
    from jaxvo.runtime import UserError
    from jaxvo.eval import to_json
    from jaxvo.eval.depth import evaluate_depth_dirs, format_depth_table

    if not (args.depth_gt and args.depth_est):
        raise UserError("depth evaluation needs both --depth-gt DIR and --depth-est DIR")
    given = [f for f, v in (("--gt", args.gt), ("--est", args.est), ("--format", args.format),
                            ("--align", args.align), ("--lengths", args.lengths), ("--plot", args.plot)) if v]
    if given:
        raise UserError(f"{', '.join(given)} apply to trajectories, not to --depth-gt/--depth-est")
    result = evaluate_depth_dirs(args.depth_gt, args.depth_est, fmt=args.depth_format, scaling=args.scale,
                                 min_depth=args.min_depth, max_depth=args.max_depth)
    print(to_json(result) if args.json else format_depth_table(result))
    for w in result["warnings"]:
        print(f"jaxvo eval: warning: {w}", file=sys.stderr)
    return 0
