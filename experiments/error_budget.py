"""Where a trajectory's error comes from: the KITTI t_err / r_err of an estimate with one part of
each frame-to-frame motion at a time replaced by the ground truth's (issue 12's "what limits
the result": rotation or translation, scale drift).

Each estimated relative pose `T_{t-1 <- t} = [R | t]` is split into its rotation `R`, its
translation's direction `t / |t|` and its length `|t|`; a row takes some of them from the
ground truth and chains the rest back into a trajectory, evaluated as `jaxvo eval` evaluates a
run (scale alignment; a quarter and a half of the path when it is under 900 m):

- `as estimated`: the estimate itself;
- `true step lengths`: the estimated rotation and direction with the true `|t|`. What is left
  once no step is too long or too short: the scale drift's share is the difference;
- `true rotations`: the true `R`, the estimated translation;
- `true directions`: the estimated `R` and `|t|` with the true direction;
- `true rotations and lengths`: only the direction of travel estimated.

    python experiments/error_budget.py GT.txt EST.txt [EST2.txt ...] [--json]

prints one table row per estimate and part (each estimate a KITTI pose file with as many
poses as GT).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from jaxvo.eval.report import evaluate
from jaxvo.eval.sequence import segment_lengths
from jaxvo.poses.files import read_kitti
from jaxvo.poses.se3 import chain_relative, relative_poses

ROWS = ("as estimated", "true step lengths", "true rotations", "true directions", "true rotations and lengths")


def _unit(t: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(t, axis=-1, keepdims=True)
    return np.where(n > 0, t / np.maximum(n, 1e-12), 0.0)


def orthonormal(poses: np.ndarray) -> np.ndarray:
    """The poses with each rotation projected onto SO(3) (SVD): pose files keep 6-9 digits, and
    chaining 600 relative poses of rotations off by 1e-5 moves r_err by 1 deg/100 m."""
    u, _, vt = np.linalg.svd(poses[:, :3, :3])
    out = np.array(poses, np.float64)
    out[:, :3, :3] = u @ vt
    return out


def mixed(gt: np.ndarray, est: np.ndarray, *, rotation: bool, direction: bool, length: bool) -> np.ndarray:
    """`(T, 4, 4)` trajectory whose relative poses take their rotation, translation direction
    and translation length from `gt` where the flag is True and from `est` elsewhere.

    The true length is scaled by the ratio of the estimate's mean step to the truth's, so that
    the row keeps the estimate's units (the evaluation aligns the scale anyway).
    """
    gt, est = orthonormal(gt), orthonormal(est)
    rg, re = relative_poses(gt), relative_poses(est)
    ng, ne = np.linalg.norm(rg[:, :3, 3], axis=-1), np.linalg.norm(re[:, :3, 3], axis=-1)
    out = re.copy()
    if rotation:
        out[:, :3, :3] = rg[:, :3, :3]
    d = _unit(rg[:, :3, 3] if direction else re[:, :3, 3])
    n = ng * (ne.mean() / max(ng.mean(), 1e-12)) if length else ne
    out[:, :3, 3] = d * n[:, None]
    return chain_relative(out, est[0])


def budget(gt: np.ndarray, est: np.ndarray) -> dict[str, tuple[float, float]]:
    """t_err (%) and r_err (deg / 100 m) of each row of the module doc."""
    flags = {ROWS[0]: (False, False, False), ROWS[1]: (False, False, True), ROWS[2]: (True, False, False),
             ROWS[3]: (False, True, False), ROWS[4]: (True, False, True)}
    lengths = segment_lengths(gt)
    gt = orthonormal(gt)
    out = {}
    for name, (r, d, n) in flags.items():
        res = evaluate(gt, mixed(gt, est, rotation=r, direction=d, length=n), fmt="kitti", align="scale",
                       lengths=lengths)
        out[name] = (float(res["t_err"]), float(res["r_err"]))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("gt", help="ground-truth KITTI pose file")
    p.add_argument("est", nargs="+", help="estimated KITTI pose files")
    p.add_argument("--json", action="store_true", help="one JSON line per estimate")
    a = p.parse_args()
    gt = read_kitti(a.gt)
    if not a.json:
        print("| estimate | " + " | ".join(ROWS) + " |\n|---|" + "---|" * len(ROWS))
    for path in a.est:
        b = budget(gt, read_kitti(path))
        if a.json:
            print(json.dumps({"gt": a.gt, "est": path, **{k: {"t_err": v[0], "r_err": v[1]} for k, v in b.items()}}))
        else:
            print(f"| {path} | " + " | ".join(f"{t:.2f} / {r:.2f}" for t, r in b.values()) + " |")


if __name__ == "__main__":
    main()
