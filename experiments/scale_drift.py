"""How a run's scale drifts along a sequence (issue 12, thirteenth session: `adapt.hold_depth_scale`).

Per chunk of frames, two medians, each divided by its median over the whole sequence (so 1.00
is "as everywhere else"; the evaluation's one global scale cannot undo a chunk away from 1):
- `step`: the estimated step's length over the true one;
- `depth` (where the run saved its depths, `--save-depth`, and the sequence has true depth):
  the saved depth's median over the true depth's median (per frame, pixels 1e-3..80 m).
A run whose depth follows its PoseNet's speed prior shows the two together: where the car slows,
`step` above 1 and `depth` above 1 in the same chunk.

    python experiments/scale_drift.py GT.txt [--true-depth SEQDIR/depth_2] LABEL=RUN [LABEL=...] [--chunk 60]

RUN is a run directory (its `poses_kitti.txt`, or `LABEL=RUN:POSES.txt` for another pose file
in it). Prints markdown table rows.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def chunked(x: np.ndarray, chunk: int) -> list[float]:
    """Medians of `x / median(x)` over consecutive chunks of `chunk` entries."""
    x = x / np.median(x)
    return [float(np.median(x[i:i + chunk])) for i in range(0, len(x), chunk)]


def step_ratio(gt: np.ndarray, est: np.ndarray) -> np.ndarray:
    """`(T - 1,)` estimated over true step length of absolute poses `(T, 4, 4)`."""
    from jaxvo.poses.se3 import relative_poses

    g = np.linalg.norm(relative_poses(gt)[:, :3, 3], axis=1)
    e = np.linalg.norm(relative_poses(est)[:, :3, 3], axis=1)
    keep = g > 1e-6  # a standing car has no ratio
    return e[keep] / g[keep]


def depth_ratio(true_dir: Path, run: Path) -> np.ndarray:
    """`(T,)` per frame, the run's saved depth median over the true depth's (1/256 units, 16-bit PNGs)."""
    import cv2

    out = []
    for i, f in enumerate(sorted(true_dir.glob("*.png"))):
        g = cv2.imread(str(f), cv2.IMREAD_UNCHANGED).astype(np.float64) / 256
        p = cv2.imread(str(run / "depth" / f"{i:06d}.png"), cv2.IMREAD_UNCHANGED).astype(np.float64) / 256
        m = (g > 1e-3) & (g < 80) & (p > 0)
        out.append(np.median(g[m]) / np.median(p[m]))
    return 1.0 / np.asarray(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("gt", type=Path)
    p.add_argument("runs", nargs="+", help="LABEL=RUN or LABEL=RUN:POSES.txt")
    p.add_argument("--true-depth", type=Path, help="the sequence's true depth folder (depth_2)")
    p.add_argument("--chunk", type=int, default=60)
    a = p.parse_args()

    from jaxvo.poses.files import read_kitti

    gt = read_kitti(a.gt)
    n = -(-(len(gt) - 1) // a.chunk)
    print("| run | what | " + " | ".join(f"{i * a.chunk}-" for i in range(n)) + " |")
    print("|---|---|" + "---|" * n)
    for spec in a.runs:
        label, _, path = spec.partition("=")
        run, _, poses = path.partition(":")
        run = Path(run)
        rows = [("step", chunked(step_ratio(gt, read_kitti(run / (poses or "poses_kitti.txt"))), a.chunk))]
        if a.true_depth and (run / "depth").is_dir():
            rows.append(("depth", chunked(depth_ratio(a.true_depth, run), a.chunk)))
        for what, c in rows:
            print(f"| {label} | {what} | " + " | ".join(f"{v:.2f}" for v in c) + " |")


if __name__ == "__main__":
    main()
