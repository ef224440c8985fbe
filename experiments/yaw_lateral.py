"""How a run's relative poses split a turn between yaw and a sideways step (issue 12, twelfth
session: the vehicle's motion model, `adapt.refine_lateral_zero`).

Over the frames that turn (true yaw above 0.3 deg a frame), two least-squares slopes against
the true yaw of each frame: the lateral part of the step (camera x over the step's length) per
degree, and the estimated yaw per degree (the yaw gain, 1 for a run that turns as much as the
truth). A camera on a car steps sideways by about half the yaw (0.0087 of the step per degree);
a run whose lateral slope is far above the truth's explains part of each turn by a sideways step.

    python experiments/yaw_lateral.py GT.txt LABEL=RUN/poses_kitti.txt [LABEL=...]

Prints one line per trajectory (the truth first), as markdown table rows.
"""

from __future__ import annotations

import argparse

import numpy as np


def yaw_deg(T: np.ndarray) -> np.ndarray:
    """`(n,)` yaw (rotation about camera y) of `(n, 4, 4)` relative poses, in degrees."""
    return np.degrees(np.arctan2(T[:, 0, 2], T[:, 2, 2]))


def slopes(rel: np.ndarray, true_yaw: np.ndarray, turning: np.ndarray) -> tuple[float, float]:
    """`(lateral per degree, yaw gain)` of relative poses `rel` over the `turning` frames."""
    t = rel[:, :3, 3]
    lateral = t[:, 0] / np.maximum(np.linalg.norm(t, axis=1), 1e-9)
    g = true_yaw[turning]
    return float(lateral[turning] @ g / (g @ g)), float(yaw_deg(rel)[turning] @ g / (g @ g))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("gt", help="true poses (KITTI format)")
    p.add_argument("runs", nargs="+", metavar="LABEL=POSES", help="estimated poses (KITTI format)")
    a = p.parse_args()
    from jaxvo.poses.files import read_kitti
    from jaxvo.poses.se3 import relative_poses

    gt = relative_poses(read_kitti(a.gt))
    true_yaw = yaw_deg(gt)
    turning = np.abs(true_yaw) > 0.3
    print(f"| trajectory | lateral / step per deg of yaw | yaw gain | ({turning.sum()} turning frames) |\n|---|---|---|---|")
    for label, path in [("truth", a.gt)] + [r.split("=", 1) for r in a.runs]:
        rel = relative_poses(read_kitti(path))
        if len(rel) != len(gt):
            raise SystemExit(f"{path}: {len(rel) + 1} poses, the truth has {len(gt) + 1}")
        lat, gain = slopes(rel, true_yaw, turning)
        print(f"| {label} | {lat:.4f} | {gain:.2f} | |")


if __name__ == "__main__":
    main()
