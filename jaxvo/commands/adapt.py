"""`jaxvo adapt`: run a pretrained model over a sequence while it adapts online (docs/adapt.md).

Thin: parses flags, opens the sequence and the checkpoint, calls
`jaxvo.run.adapt.adapt_sequence`, prints a summary or the metrics JSON.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from jaxvo.modes import ONLINE_MODES as MODES  # JAX-free: --help stays fast
from jaxvo.modes import add_meta_gradient_flags, meta_gradient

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
    add_meta_gradient_flags(p, "--online meta")
    p.add_argument("--out", type=Path, default=None, metavar="OUT_DIR",
                   help="output directory (default out/adapt/<sequence name>)")
    p.add_argument("--intrinsics", default=None, metavar="FX,FY,CX,CY|FILE",
                   help="camera intrinsics in px at the native image size (folders, videos; an "
                   "override for KITTI/TUM)")
    p.add_argument("--camera", choices=("fr1", "fr2", "fr3"), default=None,
                   help="TUM camera defaults (default: from the sequence name)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override adapt.* or meta.* settings, e.g. --set adapt.lr=5e-5 --set adapt.stride=2")
    p.add_argument("--save-depth", action="store_true",
                   help="write each frame's depth to OUT_DIR/depth/NNNNNN.png (16-bit, KITTI's "
                   "value / 256 = depth, 0 = invalid, in the network's units; metrics.json's "
                   "depth.to_metres gives the factor to metres) and depth_preview.png")
    p.add_argument("--checkpoint-every", type=int, default=50, metavar="K",
                   help="save the online state to OUT_DIR/state every K windows, for --resume "
                   "(default 50; 0: never)")
    p.add_argument("--resume", action="store_true",
                   help="continue a killed run in OUT_DIR from its last saved online state (the pose "
                   "files are cut back to it; the result equals an uninterrupted run's); a run "
                   "directory made with other settings is refused")
    p.add_argument("--json", action="store_true", help="print metrics.json's object on stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs `jaxvo adapt`; returns the exit code."""
    from jaxvo import model_io
    from jaxvo.config import override
    from jaxvo.data import open_sequence
    from jaxvo.eval import to_json
    from jaxvo.run.adapt import adapt_sequence
    from jaxvo.runtime import UserError

    for item in args.set:
        if not item.split("=", 1)[0].strip().startswith(("adapt.", "meta.")):
            raise UserError(f"--set {item!r}: only adapt.* and meta.* may change at run time "
                            "(the network is fixed by the checkpoint)")
    seq = open_sequence(args.seq, data_root=args.data, intrinsics=_intrinsics(args.intrinsics),
                        camera=args.camera)
    pre = model_io.load(args.ckpt)
    cfg = override(pre.cfg, args.set)
    online = args.online or cfg.adapt.online
    first_order = args.first_order
    if first_order is not None and online != "meta":
        flag = "--first-order" if first_order else "--exact"
        raise UserError(f"{flag} applies to --online meta only (got --online {online})")
    out = args.out or Path("out/adapt") / seq.name
    if args.checkpoint_every < 0:
        raise UserError(f"--checkpoint-every {args.checkpoint_every}: expected 0 (never) or a number of windows")
    depth = DepthWriter(out / "depth", keep=args.resume) if args.save_depth else None
    metrics = adapt_sequence(seq, cfg, pre.graphdef, pre.params, pre.source_stats, online=online,
                             first_order=first_order, out_dir=out, progress=not args.no_progress,
                             info={"ckpt": str(args.ckpt), "ckpt_step": pre.step},
                             depth_sink=depth, checkpoint_every=args.checkpoint_every, resume=args.resume)
    if depth is not None and metrics["resumed_at"]:
        depth.keep_first(metrics["frames"])
    if depth is not None:
        from jaxvo.atomic import write_atomic

        metrics["depth"] = depth.finish(seq, metrics, out)
        write_atomic(out / "metrics.json", to_json(metrics) + "\n")
    report(seq, out, metrics, _summary(metrics, out), title=f"{seq.name}: jaxvo adapt, online {online}",
           as_json=args.json)
    return 0


def report(seq, out: Path, metrics: dict, summary: str, *, title: str, as_json: bool) -> None:
    """Prints a finished run (`jaxvo adapt`, `jaxvo baseline`): its metrics as JSON on stdout
    (`--json`) or the summary lines, then the line naming the pictures drawn (stderr with JSON)."""
    from jaxvo.eval import to_json

    line = pictures(seq, out, metrics, title=title)
    if as_json:
        print(to_json(metrics))
        print(line, file=sys.stderr)
    else:
        print(summary)
        print(line)


class DepthWriter:
    """`depth_sink` of `adapt_sequence`: each frame's depth as a 16-bit PNG, written as it comes.

    Values are KITTI's convention (`png / 256` = depth, 0 = invalid) in the network's units: a
    monocular network's depth is up to scale. `finish` states the factors to metres: the
    trajectory's scale-alignment factor (one for the run) and, with true depth, the median of
    the per-frame median-scaling factors; it also draws `depth_preview.png`.
    """

    SCALE = 256.0  # PNG value per unit

    def __init__(self, out_dir: Path, *, keep: bool = False):
        """`keep`: a resumed run, whose earlier frames' PNGs stay (see `keep_first`)."""
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.frames: list[int] = []
        self._kept = sorted(int(p.stem) for p in self.dir.glob("[0-9]*.png")) if keep else []

    def keep_first(self, count: int) -> None:
        """A resumed run: the frames `< count` written before the checkpoint count as written."""
        self.frames = sorted(set(self.frames) | {i for i in self._kept if i < count})

    def __call__(self, i: int, depth) -> None:
        import numpy as np

        from jaxvo.data.image_io import write_depth

        d = np.asarray(depth, np.float32)
        d = np.where(np.isfinite(d) & (d * self.SCALE < 65535), d, 0.0)
        write_depth(self.dir / f"{i:06d}.png", d, self.SCALE)
        self.frames.append(i)

    def finish(self, seq, metrics: dict, out: Path, *, every: int | None = None) -> dict:
        """The `depth` entry of metrics.json (units, factors, metrics) and the preview sheet."""
        import numpy as np

        from jaxvo.data.image_io import read_depth

        info = {"dir": str(self.dir), "frames": len(self.frames), "png_scale": self.SCALE,
                "units": "network units (monocular depth is up to scale)",
                "to_metres": metrics.get("eval", {}).get("scale"),
                "to_metres_source": "the trajectory's scale-alignment factor (metrics.json eval.scale)"}
        if seq.has_depth:
            import cv2

            from jaxvo.eval.depth import depth_errors

            gts, ests = [], []
            for i in self.frames:
                gt = seq.load_depth(i)
                est = read_depth(self.dir / f"{i:06d}.png", self.SCALE)
                gts.append(gt)
                ests.append(cv2.resize(est, (gt.shape[1], gt.shape[0]), interpolation=cv2.INTER_NEAREST))
            errors = depth_errors(gts, [np.where(e > 0, e, 1e-3) for e in ests], scaling="median")
            info["errors"] = {k: errors[k] for k in ("abs_rel", "sq_rel", "rmse", "rmse_log", "delta1", "delta2", "delta3")}
            info["errors_protocol"] = "per-image median scaling against the sequence's true depth, 1e-3..80 m"
            info["median_scale"] = errors["scale"]
        try:
            info["preview"] = str(_depth_preview(seq, self.dir, self.frames, out / "depth_preview.png", every))
        except Exception as e:  # noqa: BLE001 - a picture must never cost the run its results
            print(f"warning: depth preview not drawn ({type(e).__name__}: {e})", file=sys.stderr)
        return info


def _depth_preview(seq, depth_dir: Path, frames: list[int], path: Path, every: int | None) -> Path:
    """A contact sheet: image and coloured depth of every k-th frame (at most 8 rows), via OpenCV."""
    import cv2
    import numpy as np

    from jaxvo.data.image_io import read_depth

    every = every or max(1, len(frames) // 8)
    rows = []
    for i in frames[::every][:8]:
        d = read_depth(depth_dir / f"{i:06d}.png", DepthWriter.SCALE)
        img = cv2.cvtColor(seq.load_image(i), cv2.COLOR_RGB2BGR)
        img = cv2.resize(img, (d.shape[1] * 2, d.shape[0] * 2), interpolation=cv2.INTER_AREA)
        disp = np.where(d > 0, 1.0 / np.maximum(d, 1e-6), 0.0)
        hi = np.percentile(disp[disp > 0], 95) if np.any(disp > 0) else 1.0
        col = cv2.applyColorMap(np.clip(disp / hi * 255, 0, 255).astype(np.uint8), cv2.COLORMAP_MAGMA)
        col = cv2.resize(col, (img.shape[1], img.shape[0]), interpolation=cv2.INTER_NEAREST)
        row = np.concatenate([img, col], 1)
        cv2.putText(row, f"frame {i}", (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1)
        rows.append(row)
    sheet = np.concatenate(rows, 0)
    if not cv2.imwrite(str(path), sheet):
        raise OSError(f"{path}: could not write the preview")
    return path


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

        fmt = seq.gt_format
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
    gradient = meta_gradient(m["first_order"])
    mode = m["online"] + (f" ({gradient})" if gradient else "")
    lines = [f"adapt    : {m['sequence']} ({m['kind']}), {m['frames']} frames, online {mode}",
             f"speed    : {m['fps']:.2f} fps ({m['step_ms']:.1f} ms/step, compile {m['compile_s']:.1f} s)",
             f"skipped  : {m['nonfinite_skips']} non-finite updates, {m['nonfinite_poses']} non-finite poses"]
    if "eval" in m:
        from jaxvo.eval import summary_line

        lines.append(f"eval     : {summary_line(m['eval'])}")
    lines.append(f"wrote    : {out}/poses_kitti.txt, poses_tum.txt, metrics.json")
    return "\n".join(lines)
