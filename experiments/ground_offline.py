"""The road attitude filter of `jaxvo adapt` (`adapt.ground_attitude`, jaxvo/poses/ground.py) on
a finished run's trajectory, offline: each frame's road normal from the run's saved depths
(`--save-depth`), the trajectory re-chained with its pitch and roll held to them at each gain,
and evaluated as `jaxvo adapt` evaluates (scale alignment, `segment_lengths`). Seconds a run, so
that the gain can be compared on many runs and on trajectories refined offline
(`experiments/refine_offline.py --out`, issue 12, fifteenth session).

    python experiments/ground_offline.py RUN POSES GT [--gains 0,0.01,0.02,0.05,0.1] [--calib CALIB]

RUN is the run's directory (its `depth/` is read), POSES a KITTI trajectory of the same frames
(e.g. RUN/poses_kitti.txt), GT the true poses; CALIB the sequence's calib.txt (the P2 or P0
line; the intrinsics of the depth's grid). One JSON line per gain (gain 0: the trajectory as
given, re-chained on SO(3)).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("poses", type=Path)
    p.add_argument("gt", type=Path)
    p.add_argument("--calib", type=Path, required=True, help="the sequence's calib.txt at the depth's size")
    p.add_argument("--gains", default="0,0.01,0.02,0.05,0.1")
    a = p.parse_args()

    import cv2

    from jaxvo.eval.report import evaluate
    from jaxvo.eval.sequence import segment_lengths
    from jaxvo.poses.files import read_kitti
    from jaxvo.poses.ground import ground_normal, hold_trajectory

    files = sorted((a.run / "depth").glob("[0-9]*.png"))
    depth = [cv2.imread(str(f), cv2.IMREAD_UNCHANGED).astype(np.float64) / 256.0 for f in files]
    line = next(x for x in open(a.calib) if x.startswith(("P2", "P0")))
    K = np.array(line.split()[1:], np.float64).reshape(3, 4)[:, :3]
    est, gt = read_kitti(a.poses), read_kitti(a.gt)
    if not len(est) == len(gt) == len(depth):
        raise ValueError(f"{a.run}: {len(est)} poses, {len(gt)} true poses, {len(depth)} depths")
    normals = [ground_normal(d, K) for d in depth]
    for g in (float(x) for x in a.gains.split(",")):
        held = hold_trajectory(est, normals, g)
        r = evaluate(gt, held, fmt="kitti", align="scale", lengths=segment_lengths(gt))
        print(json.dumps({"run": str(a.run), "poses": a.poses.name, "gain": g,
                          "t_err": round(r["t_err"], 3), "r_err": round(r["r_err"], 3)}), flush=True)


if __name__ == "__main__":
    main()
