"""The pose refinement of `jaxvo adapt` (`adapt.refine_*`), run offline on a finished run's network
poses and saved depths, so that refinement settings can be compared on many sequences in
seconds each instead of a run each (issue 12).

The run is one without refinement that saved its depths (`jaxvo adapt ... --set
adapt.refine_levels=0 --save-depth --out RUN`): its poses are the network's, and its depth of
frame t is the one the online refinement holds fixed for the pair (t - 1, t). The pairs go
through `jaxvo.meta.online.refine_outputs`, the online step's own refinement, in chunks of
frames, with the shipped model's `adapt` settings and any `--set adapt.KEY=VALUE`; the result is
evaluated as `jaxvo adapt` evaluates (`jaxvo.eval.sequence.segment_lengths`, scale alignment).
The depths come back from 16-bit PNGs (1/256 of a unit), so the poses agree with an online run
of the same settings to that rounding, not bit for bit.

    python experiments/refine_offline.py RUN SEQDIR GT [--set adapt.KEY=VALUE ...] [--out EST.txt]

e.g. `--set adapt.refine_tilt=False` (c = 3 alone), `--set adapt.refine_tilt_degree=1` (the plane),
`--set adapt.refine_lateral_zero=on` (the vehicle's motion model; the shipped "kitti" is "on" here:
the sequences are KITTI-layout), `--set adapt.ground_attitude=off` (the refined chain without the
road attitude filter, jaxvo/poses/ground.py, which then runs on the saved depths).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


def load_run(run: Path, seqdir: Path):
    """`(rel (T-1, 4, 4), images (T, H, W, 3), depth (T, H, W, 1), K (3, 3))` of a run and its sequence."""
    import cv2

    from jaxvo.poses.files import read_kitti
    from jaxvo.poses.se3 import relative_poses

    rel = relative_poses(read_kitti(run / "poses_kitti.txt")).astype(np.float32)
    files = sorted((seqdir / "image_2").glob("*.png"))
    images = np.stack([cv2.cvtColor(cv2.imread(str(f)), cv2.COLOR_BGR2RGB) for f in files]).astype(np.float32) / 255
    depth = np.stack([cv2.imread(str(f), cv2.IMREAD_UNCHANGED) for f in sorted((run / "depth").glob("[0-9]*.png"))])
    depth = np.maximum(depth.astype(np.float32) / 256.0, 1e-3)[..., None]
    line = next(x for x in open(seqdir / "calib.txt") if x.startswith(("P2", "P0")))
    K = np.array(line.split()[1:], np.float32).reshape(3, 4)[:, :3]
    if not len(rel) + 1 == len(images) == len(depth):
        raise ValueError(f"{run}: {len(rel) + 1} poses, {len(images)} images, {len(depth)} depths")
    if images.shape[1:3] != depth.shape[1:3]:
        raise ValueError(f"{run}: depth {depth.shape[1:3]} against images {images.shape[1:3]} (render at the model's size)")
    return rel, images, depth, K


def refine_run(rel, images, depth, K, adapt, *, chunk: int = 50) -> np.ndarray:
    """`(T-1, 4, 4)` refined relative poses: pair j (frames j -> j + 1) with target j + 1, refined
    by `refine_outputs` with `adapt` (an `AdaptConfig`), `chunk` pairs a call."""
    import jax

    from jaxvo.meta.online import refine_outputs

    f = jax.jit(lambda window, out: refine_outputs(window, out, adapt)["T_prev_cur"])
    out = []
    for i in range(0, len(rel), chunk):
        j = np.arange(i, min(i + chunk, len(rel)) + 1)  # frames: the chunk's pairs and their targets
        window = {"images": images[j][None], "K": K[None]}
        out.append(np.asarray(f(window, {"T_prev_cur": rel[j[:-1]], "depth": depth[j, ..., 0]})))
    return np.concatenate(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("seqdir", type=Path)
    p.add_argument("gt", type=Path)
    p.add_argument("--set", action="append", default=[], metavar="adapt.KEY=VALUE",
                   help="override the shipped model's adapt.* settings (as jaxvo adapt --set)")
    p.add_argument("--out", type=Path, help="write the refined trajectory here (KITTI format)")
    a = p.parse_args()

    from jaxvo.config import override
    from jaxvo.eval.report import evaluate
    from jaxvo.eval.sequence import segment_lengths
    from jaxvo.meta.online import for_sequence
    from jaxvo.poses.files import read_kitti, write_kitti
    from jaxvo.poses.se3 import chain_relative
    from jaxvo.run.demo import shipped_config

    adapt = for_sequence(override(shipped_config(), a.set), "kitti").adapt
    t0 = time.perf_counter()
    rel, images, depth, K = load_run(a.run, a.seqdir)
    est = chain_relative(refine_run(rel, images, depth, K, adapt))
    if adapt.ground_attitude == "on":  # the road attitude filter of `jaxvo adapt`'s pose writer
        from jaxvo.poses.ground import ground_normal, hold_trajectory

        est = hold_trajectory(est, [ground_normal(d[..., 0], K) for d in depth], adapt.ground_gain)
    if a.out:
        write_kitti(a.out, est)
    gt = read_kitti(a.gt)
    r = evaluate(gt, est, fmt="kitti", align="scale", lengths=segment_lengths(gt))
    settings = {k: getattr(adapt, k) for k in ("refine_levels", "refine_far_weight", "refine_tilt",
                                                  "refine_tilt_prior", "refine_tilt_degree", "refine_lateral_zero",
                                                  "ground_attitude", "ground_gain")}
    print(json.dumps({"run": str(a.run), **settings, "t_err": round(r["t_err"], 3),
                      "r_err": round(r["r_err"], 3), "s": round(time.perf_counter() - t0, 1)}))


if __name__ == "__main__":
    main()
