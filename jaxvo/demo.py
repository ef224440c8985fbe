"""`jaxvo demo`: the whole pipeline on a synthetic unseen-domain sequence, in minutes on a CPU.

Until meta-pretraining and online adaptation land (`jaxvo pretrain` / `jaxvo adapt`), the demo
shows each part that exists, on real data formats:

1. renders (once, cached) a `town_fog` sequence in KITTI layout;
2. checks view synthesis (Eq. 1) with the sequence's exact depth and poses;
3. runs the VO network of the chosen config over the stream (frozen and untrained: the number
   is a floor, not a result) and times exact and first-order meta-gradient steps (Eq. 3);
4. writes the trajectory in KITTI and TUM formats, evaluates it against ground truth with a
   named alignment, and plots it.
"""

from __future__ import annotations

import functools
import json
import time
from pathlib import Path

import numpy as np


def run_demo(out: Path, *, config_name: str = "cpu", frames: int = 120, seed: int = 0) -> dict:
    import jax
    import jax.numpy as jnp
    from tqdm import tqdm

    from jaxvo import config
    from jaxvo.data import open_sequence, stream_windows
    from jaxvo.data.synth import ensure_dataset
    from jaxvo.eval import TrajectoryWriter, chain_relative, evaluate, summary_line
    from jaxvo.eval.plots import plot_evaluation
    from jaxvo.geometry import inverse_warp, pose_vec_to_matrix
    from jaxvo.meta import initial_state, meta_value_and_grad, task_loss
    from jaxvo.nets import model

    cfg = config.load_config(config_name)
    m = cfg.model
    out.mkdir(parents=True, exist_ok=True)
    report: dict = {"config": cfg.name, "size": [m.height, m.width], "window": m.window}

    print(f"[1/4] synthetic target sequence: town_fog 09, {frames} frames at {m.height}x{m.width}")
    root = ensure_dataset("town_fog", seqs=["09"], frames=frames, size=(m.height, m.width), seed=seed,
                          progress=True)
    seq = open_sequence("09", data_root=root)

    print("[2/4] view synthesis with exact depth and pose (Eq. 1)")
    errs, errs_id = [], []
    for t in range(0, seq.num_frames - 1, max(1, seq.num_frames // 8)):
        src, tgt = (jnp.asarray(seq.load_image(i), jnp.float32)[None] / 255 for i in (t, t + 1))
        depth = jnp.asarray(seq.load_depth(t + 1))[None, ..., None]
        K = jnp.asarray(seq.K, jnp.float32)[None]
        T = jnp.asarray(np.linalg.inv(seq.gt_poses[t]) @ seq.gt_poses[t + 1], jnp.float32)[None]
        for pose, acc in ((T, errs), (jnp.eye(4)[None], errs_id)):
            warped, valid = inverse_warp(src, depth, pose, K)
            ok = np.asarray((valid[..., 0] > 0) & (depth[..., 0] > 0))
            acc.append(float(np.median(np.abs(np.asarray(warped - tgt)).mean(-1)[ok])))
    report["warp_median_abs_err"] = {"exact_pose": float(np.mean(errs)), "identity_pose": float(np.mean(errs_id))}
    print(f"      median |I_hat - I|: {np.mean(errs):.4f} with the true pose, {np.mean(errs_id):.4f} without motion")

    print(f"[3/4] VO network ({cfg.name} config, untrained, frozen) over the stream")
    graphdef, params, stats = model.init(jax.random.PRNGKey(seed), m)
    report["params"] = {k: model.num_params(params, k) for k in params}
    state = initial_state(stats, cfg, 1)
    kw = dict(graphdef=graphdef, cfg=cfg, beta=cfg.meta.beta, carry_index=0)
    forward = jax.jit(lambda p, s, d: task_loss(p, s, d, **kw))
    windows = [{k: jnp.asarray(v)[None] for k, v in w.items() if k in ("images", "K")}
               for w in stream_windows(seq, m.window, size=(m.height, m.width))]
    rel, losses = [], []
    t0 = time.perf_counter()
    for i, w in enumerate(tqdm(windows, unit="win", desc="      frozen")):
        loss, aux = forward(params, state, w)
        state = aux["state"]
        poses = np.asarray(pose_vec_to_matrix(aux["pose"][0]), np.float64)
        rel.extend(poses if i == 0 else poses[-1:])  # first window: all its pairs; then the newest
        losses.append(float(loss))
    report["frozen_fps"] = len(windows) / (time.perf_counter() - t0)
    for first_order in (True, False):
        step = jax.jit(functools.partial(meta_value_and_grad, alpha=cfg.meta.inner_lr, first_order=first_order, **kw))
        s0 = initial_state(stats, cfg, 1)
        t0 = time.perf_counter()
        jax.block_until_ready(step(params, s0, windows[0], windows[1]))
        compile_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        jax.block_until_ready(step(params, s0, windows[0], windows[1]))
        name = "meta_first_order" if first_order else "meta_exact"
        report[name] = {"compile_s": round(compile_s, 2), "step_s": round(time.perf_counter() - t0, 4)}
        print(f"      {name}: {report[name]['step_s']:.3f} s per step (compile {compile_s:.1f} s)")

    print("[4/4] trajectory files, evaluation and plot")
    est = chain_relative(np.stack(rel))
    with TrajectoryWriter(out / "poses_kitti.txt", out / "poses_tum.txt") as writer:
        for pose, stamp in zip(est, seq.stamps):
            writer.write(pose, stamp)
    gt = seq.gt_poses[: len(est)]
    path_len = float(np.sum(np.linalg.norm(np.diff(gt[:, :3, 3], axis=0), axis=1)))
    lengths = tuple(float(x) for x in np.round([path_len / 4, path_len / 2], 1))
    result = evaluate(gt, est, fmt="kitti", align="scale", lengths=lengths)
    report["eval_untrained"] = {k: result[k] for k in ("t_err", "r_err", "align", "scale", "protocol") if k in result}
    plot_evaluation(out / "trajectory.png", gt, {"untrained, frozen": est}, results=result,
                    title="jaxvo demo: " + summary_line(result))
    (out / "metrics.json").write_text(json.dumps(report, indent=2, default=float))
    print(f"      {summary_line(result)}  (untrained network: pretraining lands with `jaxvo pretrain`)")
    print(f"      wrote {out}/poses_kitti.txt, poses_tum.txt, trajectory.png, metrics.json")
    return report
