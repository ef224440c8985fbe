"""A run's depth skewed left to right (issue 12, sixteenth session: the held-out fog sequences).

Per frame, the mean log-depth of the image's right half minus its left half, over the pixels
where the sequence's true depth is valid (1e-3..80 m), for the truth and for each run's saved
depths (`--save-depth`; scale does not matter: a difference of logs). Averaged over the frames
where the truth goes straight (|yaw| < 0.05 deg a frame) and over all frames. A depth that is
deeper on one side than the truth turns, through the pose refinement, into yaw on the straights.

    python experiments/depth_asymmetry.py SEQDIR GT.txt LABEL=RUN [LABEL=RUN ...] [--every 3]

Prints markdown table rows.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def asymmetry(depth: np.ndarray, valid: np.ndarray) -> float:
    """Mean log depth of the right half minus the left half, over `valid` pixels."""
    L = np.log(np.maximum(depth, 1e-6))
    right = np.zeros_like(valid)
    right[:, depth.shape[1] // 2:] = True
    return float(L[valid & right].mean() - L[valid & ~right].mean())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("seqdir", type=Path)
    p.add_argument("gt", type=Path)
    p.add_argument("runs", nargs="+", help="LABEL=RUN (a run directory with depth/)")
    p.add_argument("--every", type=int, default=3, help="every k-th frame (default 3)")
    a = p.parse_args()

    import cv2
    from yaw_lateral import yaw_deg

    from jaxvo.data import open_sequence
    from jaxvo.data.image_io import read_depth
    from jaxvo.poses.files import read_kitti
    from jaxvo.poses.se3 import relative_poses

    seq = open_sequence(str(a.seqdir))
    gt = read_kitti(a.gt)
    straight = np.r_[False, np.abs(yaw_deg(relative_poses(gt))) < 0.05]
    runs = dict(r.split("=", 1) for r in a.runs)
    frames = range(0, len(gt), a.every)
    rows: dict[str, list[float]] = {"truth": [], **{k: [] for k in runs}}
    for i in frames:
        t = np.asarray(seq.load_depth(i), np.float64)
        ok = (t > 1e-3) & (t < 80)
        rows["truth"].append(asymmetry(t, ok))
        for label, run in runs.items():
            d = read_depth(Path(run) / "depth" / f"{i:06d}.png", 256.0).astype(np.float64)  # `--save-depth`'s PNGs
            if d.shape != t.shape:
                d = cv2.resize(d, (t.shape[1], t.shape[0]), interpolation=cv2.INTER_NEAREST)
            rows[label].append(asymmetry(d, ok))
    st = straight[list(frames)]
    truth = np.array(rows["truth"])
    print("| depth | right - left mean log depth, straights | all frames | minus the truth's, straights |")
    print("|---|---|---|---|")
    for label, v in rows.items():
        v = np.array(v)
        diff = "" if label == "truth" else f"{(v[st] - truth[st]).mean():+.4f}"
        print(f"| {label} | {v[st].mean():+.4f} | {v.mean():+.4f} | {diff} |")


if __name__ == "__main__":
    main()
