"""Which motions has a model's PoseNet learned? Per-axis agreement of its predicted relative
poses with the ground truth on a sequence, split by motion size, and whether the photometric
loss's gradient at the prediction points toward the truth (issue 12's diagnosis).

    python experiments/pose_diagnostics.py --ckpt experiments/runs/cpu_vo/meta-s0 --preset town_sunny --seq 00 --frames 500
    python experiments/pose_diagnostics.py --ckpt jaxvo/pretrained/mini_batch8_wide_jitter_online-town_sunny.npz --preset town_sunny --seq 00 --frames 200

For each window start t (every `--every` frames) the frozen network predicts `T_{t <- t+1}`;
rotations are compared as the Euler angles `(rx, ry, rz)` of jaxvo's convention
(`R = Rz Ry Rx`; for a camera, rx is pitch, ry yaw, rz roll). The gradient check differentiates
the multi-scale appearance loss of the first pair, at the network's own depth, with respect to
the pose vector, and reports how often `-grad` has the sign of `truth - prediction`. `gain` is
the least-squares slope of the prediction on the truth (1: motions at their size; 0.5: every
turn read as half the turn). The
cross-correlation matrix (predicted axis against true axis) shows which true motion each output
follows: a PoseNet that reads one cue has every row alike.
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ckpt", required=True, help="run directory or .npz model")
    p.add_argument("--preset", default="town_sunny", help="synthetic preset (default town_sunny)")
    p.add_argument("--seq", default="00")
    p.add_argument("--frames", type=int, default=500)
    p.add_argument("--every", type=int, default=3, help="frames between window starts (default 3)")
    p.add_argument("--json", action="store_true", help="one JSON line instead of the table")
    args = p.parse_args()

    import jax
    import jax.numpy as jnp

    from jaxvo import model_io
    from jaxvo.data import load_window
    from jaxvo.data.synth import open_synth
    from jaxvo.geometry import inverse_warp, matrix_to_euler, pose_vec_to_matrix, scale_intrinsics
    from jaxvo.losses import appearance_loss
    from jaxvo.nets import model
    from jaxvo.nets.statistics import stream_stats
    from jaxvo.poses.se3 import relative_poses

    pre = model_io.load(args.ckpt)
    m = pre.cfg.model
    seq = open_synth(args.preset, args.seq, frames=args.frames, size=(m.height, m.width), seed=0)
    rel = relative_poses(seq.gt_poses)  # T_{t <- t+1}
    carry = model.init_carry(m, 1)
    forward = jax.jit(lambda x: model.apply(pre.graphdef, pre.params, stream_stats(pre.source_stats, 1), x, carry,
                                            beta=1.0, downsample=m.input_downsample)[0])

    def pair_loss(vec, images, depths, K):
        total, (h, w) = 0.0, images.shape[2:4]
        for d in depths:
            hs, ws = d.shape[2:4]
            img = images if hs == h else jax.image.resize(images, images.shape[:2] + (hs, ws, 3), "linear")
            warped, valid = inverse_warp(img[:, 0], d[:, 1], pose_vec_to_matrix(vec)[None],
                                         scale_intrinsics(K, ws / w, hs / h))
            total = total + appearance_loss(img[:, 1], warped, valid)
        return total

    grad = jax.jit(jax.grad(pair_loss))
    pred, truth, grads = [], [], []
    for t in range(0, seq.num_frames - m.window_len, args.every):
        win = load_window(seq, t + np.arange(m.window_len), (m.height, m.width))
        images, K = jnp.asarray(win["images"])[None], jnp.asarray(win["K"])[None]
        out = forward(images)
        vec = out["pose"][0, 0]
        pred.append(np.asarray(vec))
        truth.append(np.concatenate([np.asarray(matrix_to_euler(jnp.asarray(rel[t][:3, :3]))), rel[t][:3, 3]]))
        grads.append(np.asarray(grad(vec, images, out["depth"], K)))
    pred, truth, grads = np.array(pred), np.array(truth), np.array(grads)

    rows = []
    for k, name in enumerate(("rx (pitch)", "ry (yaw)", "rz (roll)", "tx", "ty", "tz")):
        row = {"axis": name, "truth_std": float(truth[:, k].std()), "pred_std": float(pred[:, k].std()),
               "corr": float(np.corrcoef(pred[:, k], truth[:, k])[0, 1]),
               # least-squares slope of prediction on truth: 1 follows the motion at its size,
               # below 1 under-estimates it (a turn read as a smaller turn)
               "gain": float(np.cov(pred[:, k], truth[:, k])[0, 1] / truth[:, k].var(ddof=1))}
        if k < 3:
            small = np.abs(truth[:, k]) < np.radians(0.5)
            row["n_large"] = int((~small).sum())
            row["corr_small"] = float(np.corrcoef(pred[small, k], truth[small, k])[0, 1]) if small.sum() > 5 else None
            row["corr_large"] = float(np.corrcoef(pred[~small, k], truth[~small, k])[0, 1]) if (~small).sum() > 5 else None
            need = truth[:, k] - pred[:, k]
            big = np.abs(need) >= np.median(np.abs(need))
            row["grad_points_to_truth"] = float(np.mean(np.sign(-grads[big, k]) == np.sign(need[big])))
        rows.append(row)
    names = ("rx", "ry", "rz", "tx", "ty", "tz")
    cross = np.corrcoef(np.concatenate([pred, truth], axis=1).T)[:6, 6:]  # [predicted, true]
    if args.json:
        print(json.dumps({"ckpt": str(args.ckpt), "step": pre.step, "sequence": f"{args.preset}/{args.seq}",
                          "windows": len(pred), "rows": rows, "cross_corr": np.round(cross, 3).tolist()}))
        return
    print(f"{args.ckpt} (step {pre.step}) on {args.preset}/{args.seq}, {len(pred)} windows")
    print("| axis | truth std | pred std | corr | gain | corr, |truth| < 0.5 deg | corr, larger | windows larger | -grad toward truth |")
    print("|---|---|---|---|---|---|---|---|---|")
    fmt = lambda v: "n/a" if v is None else f"{v:+.2f}"  # noqa: E731
    for r in rows:
        print(f"| {r['axis']} | {r['truth_std']:.4f} | {r['pred_std']:.4f} | {r['corr']:+.2f} | {r['gain']:+.2f} | {fmt(r.get('corr_small'))} | "
              f"{fmt(r.get('corr_large'))} | {r.get('n_large', '')} | "
              + (f"{r['grad_points_to_truth']:.2f}" if "grad_points_to_truth" in r else "") + " |")
    print("\nCorrelation of each predicted axis (rows) with each true axis (columns):")
    print("| predicted | " + " | ".join(f"true {n}" for n in names) + " |")
    print("|---|" + "---|" * 6)
    for i, n in enumerate(names):
        print(f"| {n} | " + " | ".join(f"{cross[i, j]:+.2f}" for j in range(6)) + " |")


if __name__ == "__main__":
    main()
