"""The host loop of online adaptation: a pretrained model over a sequence, poses as they come.

`adapt_sequence` feeds the windows of a sequence (prefetched in a thread) to one jitted step of
`jaxvo.meta.online` (`none`, `naive` Eq. 2, `meta` Eq. 3), chains the relative poses into
`poses_kitti.txt` / `poses_tum.txt` (flushed per pose, so a crash keeps every pose so far),
evaluates against ground truth where the sequence has it, and writes `metrics.json`. With
`checkpoint_every = K` it saves the online state every K windows (`jaxvo.run.resume`), and
`resume=True` continues a killed run from its last save: the pose files are cut back to that
point, and the rest of the run is the uninterrupted run's, bit for bit on CPU.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import Callable

import jax
import numpy as np

from jaxvo.config import Config, adapt_stride
from jaxvo.meta.online import (RULES, check_mode, feature_beta, for_sequence, init_online_state, init_reference_state,
                               make_reference_step, make_step, run_time_config, steps_reference)
from jaxvo.poses.ground import ground_normal, hold_attitude
from jaxvo.poses.se3 import nearest_rigid
from jaxvo.runtime import peak_rss_mb


def _update_sizes(update: list[float], inner: list[float], online: str) -> dict:
    """Per-step `|theta_{t+1} - theta_t|`, and for meta `|theta' - theta_t|` and their ratio
    (the first meta window applies no update and is left out)."""
    two = RULES[online].two_windows
    first = 1 if two else 0
    up = np.asarray(update[first:], np.float64)
    out = {"update_norm": up.tolist(), "update_norm_median": float(np.median(up)) if up.size else None}
    if two:
        inn = np.asarray(inner[first:], np.float64)
        ratio = inn / np.maximum(up, 1e-30)
        out.update(inner_norm=inn.tolist(), inner_over_update=ratio.tolist(),
                   inner_over_update_median=float(np.median(ratio)) if ratio.size else None)
    return out


def adapt_sequence(seq, cfg: Config, graphdef, params, source_stats: dict, *, online: str | None = None,
                   first_order: bool | None = None, out_dir: str | os.PathLike, step: Callable | None = None,
                   progress: bool = True, prefetch_buffer: int = 2, info: dict | None = None,
                   depth_sink: Callable[[int, np.ndarray], None] | None = None,
                   checkpoint_every: int = 0, resume: bool = False) -> dict:
    """Runs the model over `seq` while it adapts online, writing poses as they are estimated.

    Args:
        seq: a `jaxvo.data.Sequence` (at least `cfg.model.window_len` frames).
        cfg: configuration; `cfg.adapt` gives mode, learning rate and stride (resolved for the
            sequence's kind: `jaxvo.meta.online.for_sequence`).
        graphdef, params, source_stats: the pretrained model (`F_s` for feature alignment).
        online: 'none', 'naive' or 'meta' (default `cfg.adapt.online`).
        first_order: meta only: first-order meta-gradient (default `cfg.meta.first_order`).
        out_dir: where `poses_kitti.txt`, `poses_tum.txt` (flushed per pose) and `metrics.json`
            are written.
        step: a step from `make_step` for the same graphdef, cfg and mode (to compile once across
            runs); built when None.
        progress: show a tqdm bar (stderr).
        prefetch_buffer: windows loaded ahead in a background thread.
        info: extra JSON-ready entries for the metrics (e.g. the checkpoint, `ckpt`); they are
            part of the run's record, so a resume with another model is refused.
        depth_sink: called as `depth_sink(frame_index, depth (H, W))` once per frame, in order,
            with the depth (network units) of the forward that gave the frame's pose; the first
            window gives all its frames, each later one its newest `s`. A resumed run calls it
            for the frames after its checkpoint only.
        checkpoint_every: save the online state to `out_dir/state` every this many windows
            (`jaxvo.run.resume`; 0: never).
        resume: continue from the latest checkpoint in `out_dir/state` (from the start when there
            is none): the pose files are cut back to it, and the run goes on exactly as an
            uninterrupted one.

    Returns:
        the metrics dict also written to `metrics.json`: `frames`, `windows`, `fps` (frames per
        second of wall time with forward, loss, backward and update, compile excluded),
        `compile_s`, `wall_s`, `step_ms`, `online`, `first_order` (None without a meta-gradient), `nonfinite_skips`,
        `nonfinite_poses`, `loss_mean`, `peak_rss_mb`, `resumed_at` (windows), and with ground
        truth `eval` plus its headline numbers (`t_err`, `r_err` or `rpe_trans_rmse`,
        `ate_rmse`) and `align`.

    Raises:
        ValueError: a resume whose saved record differs from this run's (the fields named), or
            pose files shorter than the checkpoint.
    """
    from tqdm import tqdm

    from jaxvo.data import prefetch, stream_windows, window_starts
    from jaxvo.data.windows import scaled_K
    from jaxvo.eval import TrajectoryWriter, to_json
    from jaxvo.records import record
    from jaxvo.run.resume import Checkpoints, HostState

    online = cfg.adapt.online if online is None else online
    first_order = cfg.meta.first_order if first_order is None else bool(first_order)
    cfg = for_sequence(cfg, seq.kind)  # `step`, when given, must be built for this config
    check_mode(cfg, online)
    n, stride = cfg.model.window_len, adapt_stride(cfg)
    size = (cfg.model.height, cfg.model.width)
    if seq.num_frames < n:
        raise ValueError(f"sequence {seq.name}: {seq.num_frames} frames, fewer than the window of {n}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    run = {"sequence": seq.name, "frames": seq.num_frames, "online": online,
           "first_order": bool(first_order) if RULES[online].two_windows else None,
           **(info or {})}
    ckpts = Checkpoints(out_dir, record(cfg, run), every=checkpoint_every, resume=resume)
    state = init_online_state(params, source_stats, cfg, online=online)
    # With adapt.depth_scale_anchor a learning rule's run steps the frozen network beside it
    # (`_Reference`), whose state is saved and restored with the run's.
    ref = _Reference(graphdef, cfg, params, source_stats) if steps_reference(cfg, online) else None
    restored, host = ckpts.latest(state if ref is None else (state, ref.state)) if resume else (None, None)
    if restored is not None:
        if ref is None:
            state = restored
        else:
            state, ref.state = restored
        host.resumed_at.append(host.windows)
        poses = list(_cut_pose_files(out_dir, host.poses))
    else:
        host, poses = HostState(), []
    step = step or make_step(graphdef, cfg, online=online, first_order=first_order)
    starts = window_starts(seq.num_frames, n, stride=stride)
    last_end = int(starts[-1]) + n - 1
    stamps = np.asarray(seq.stamps, np.float64)
    last_rel = np.asarray(host.last_rel, np.float64)

    # adapt.ground_attitude: each written pose's pitch and roll held to the road plane of its
    # frame's depth (jaxvo/poses/ground.py); the world's `up` is the filter's state, saved with the host's.
    ground = cfg.adapt.ground_attitude == "on"
    up = None if host.ground_up is None else np.asarray(host.ground_up, np.float64)

    def normal(depth: np.ndarray) -> np.ndarray | None:
        return ground_normal(depth, scaled_K(seq.K, seq.image_size, depth.shape))

    def emit(rel: np.ndarray, out: dict, indices: np.ndarray, pairs: int, writer, *, first: bool = False) -> None:
        """The newest `pairs` relative poses of a window (frames `indices`) onto the trajectory
        and the pose files, and their frames' depths to `depth_sink` (frame 0's too when `first`)."""
        nonlocal last_rel, up
        depth = np.asarray(out["depth"]) if ground or depth_sink is not None else None
        if ground and first:  # frame 0's camera is the world: its normal is the world's up
            up = hold_attitude(poses[0], normal(depth[0]), None, cfg.adapt.ground_gain)[1]
        for j, (T, i) in enumerate(zip(rel[-pairs:], indices[-pairs:]), start=len(indices) - pairs):
            if not np.all(np.isfinite(T)):
                T = last_rel
                host.bad_poses += 1
            last_rel = T
            pose = poses[-1] @ nearest_rigid(T)  # float32 rotations, kept on SE(3)
            if ground:
                pose, up = hold_attitude(pose, normal(depth[j]), up, cfg.adapt.ground_gain)
            poses.append(pose)
            writer.write(pose, stamps[i])
        if depth_sink is not None:
            for j in range(len(indices) - pairs - int(first), len(indices)):
                depth_sink(int(indices[j]), depth[j])

    t_start = time.perf_counter()
    windows = stream_windows(seq, n, size=size, stride=stride, start=int(starts[host.windows])) \
        if host.windows < len(starts) else iter(())
    matched = _matcher(cfg)
    windows = map(matched, windows)  # on the prefetch thread
    try:
        with TrajectoryWriter(out_dir / "poses_kitti.txt", out_dir / "poses_tum.txt", append=bool(poses)) as writer, \
                prefetch(windows, prefetch_buffer) as windows, \
                tqdm(total=len(starts), initial=host.windows, unit="win", desc=f"adapt {online}",
                     disable=not progress) as bar:
            if not poses:
                poses.append(np.eye(4))
                writer.write(poses[0], stamps[0])
            for k, win in enumerate(windows, start=host.windows):
                t0 = time.perf_counter()
                state, out = step(state, _step_input(win, ref))
                rel = np.asarray(out["T_prev_cur"], np.float64)  # waits for the step
                host.step_s.append(time.perf_counter() - t0)
                host.losses.append(float(out["loss"]))
                host.update_norms.append(float(out["update_norm"]))
                host.inner_norms.append(float(out["inner_norm"]))
                host.drifts.append(float(out["align_drift"]))
                host.gate_shut += int(out["gate_shut"])
                emit(rel, out, win["indices"], n - 1 if k == 0 else stride, writer, first=k == 0)
                host.windows, host.poses, host.last_rel = k + 1, len(poses), last_rel.tolist()
                host.ground_up = None if up is None else up.tolist()
                ckpts.maybe_save(state if ref is None else (state, ref.state),
                                 dataclasses.replace(host, wall_s=host.wall_s + time.perf_counter() - t_start))
                bar.update(1)
                if len(host.step_s) == 1:
                    bar.set_postfix(compile=f"{host.step_s[0]:.1f}s")
            if last_end < seq.num_frames - 1:  # s > 1: the frames after the last complete window
                from jaxvo.data import load_window

                tail = load_window(seq, np.arange(seq.num_frames - n, seq.num_frames), size)
                frozen = make_step(graphdef, cfg, online="none")
                t0 = time.perf_counter()
                state, out = frozen(state, _step_input(matched(tail)))
                rel = np.asarray(out["T_prev_cur"], np.float64)
                host.step_s.append(time.perf_counter() - t0)
                left = seq.num_frames - 1 - last_end
                emit(rel, out, tail["indices"], left, writer)
    finally:
        ckpts.close()
    wall_s = host.wall_s + time.perf_counter() - t_start

    step_s = host.step_s
    steady = np.median(step_s[1:]) if len(step_s) > 1 else 0.0
    compile_s = max(step_s[0] - steady, 0.0) if step_s else 0.0
    finite_losses = [x for x in host.losses if np.isfinite(x)]
    metrics: dict = {
        "sequence": seq.name, "kind": seq.kind, "gt_format": seq.gt_format, "frames": len(poses), "windows": len(starts),
        "online": online, "first_order": run["first_order"],
        "fps": len(poses) / max(wall_s - compile_s, 1e-9), "compile_s": compile_s, "wall_s": wall_s,
        "step_ms": 1e3 * float(steady), "nonfinite_skips": int(state.skips), "nonfinite_poses": host.bad_poses,
        "loss_mean": float(np.mean(finite_losses)) if finite_losses else float("nan"),
        **run_settings(cfg, online), "resumed_at": host.resumed_at, "peak_rss_mb": peak_rss_mb(), "device": jax.devices()[0].platform, **(info or {}),
    }
    if RULES[online].learns:
        metrics.update(_update_sizes(host.update_norms, host.inner_norms, online))
    if RULES[online].two_windows and cfg.adapt.gate != "off":
        metrics["gate_shut"] = host.gate_shut  # windows whose update the gate skipped
    if cfg.meta.align == "window":
        metrics.update(align_drift=host.drifts, align_drift_median=float(np.median(host.drifts)))
    if seq.gt_poses is not None:
        from jaxvo.eval.sequence import evaluate_sequence, headline

        result = evaluate_sequence(seq, np.stack(poses))
        metrics.update(headline(result))
        metrics["eval"] = result
    from jaxvo.atomic import write_atomic

    write_atomic(out_dir / "metrics.json", to_json(metrics) + "\n")
    return metrics


def _cut_pose_files(out_dir: Path, count: int) -> np.ndarray:
    """Cuts `poses_kitti.txt` and `poses_tum.txt` back to their first `count` poses (atomically)
    and returns those poses, read back exactly (the files hold float64's shortest repr)."""
    from jaxvo.atomic import write_atomic
    from jaxvo.eval import read_kitti

    kitti, tum = out_dir / "poses_kitti.txt", out_dir / "poses_tum.txt"
    for path in (kitti, tum):
        lines = path.read_text(encoding="utf-8").splitlines(keepends=True) if path.is_file() else []
        header = [x for x in lines[:1] if x.startswith("#")]
        data = lines[len(header):]
        if len(data) < count:
            raise ValueError(f"{path}: {len(data)} poses, fewer than the {count} of the checkpoint in "
                             f"{out_dir / 'state'}; run without --resume to start over")
        write_atomic(path, "".join(header + data[:count]))
    return read_kitti(kitti)


def run_settings(cfg: Config, online: str) -> dict:
    """The settings of a run that decide its poses, as `metrics.json` records them: the config's
    name, size, window, stride, the update rule and its rates, alignment, and the run-time loss's
    epipolar weight, the pose refinement and its feedback, and the road attitude filter."""
    rule, loss = RULES[online], run_time_config(cfg).loss
    return {"config": cfg.name, "size": [cfg.model.height, cfg.model.width], "window_len": cfg.model.window_len,
            "stride": adapt_stride(cfg), "lr": cfg.adapt.lr, "optimizer": cfg.adapt.optimizer if rule.learns else None,
            "beta": feature_beta(cfg), "align_unit": cfg.meta.align, "lstm_state": cfg.meta.lstm_state,
            "weight_decay": cfg.adapt.weight_decay, "anchor": cfg.adapt.anchor,
            "lambda_e": loss.lambda_e, "loss_lateral_zero": loss.lateral_zero if rule.learns else None,
            "hold_depth_scale": loss.hold_depth_scale if rule.learns else None,
            "depth_scale_anchor": loss.depth_scale_anchor if rule.learns else None,
            "inner_lr": cfg.meta.inner_lr if rule.two_windows else None,
            "gate": cfg.adapt.gate if rule.two_windows else None, "refine_levels": cfg.adapt.refine_levels,
            "refine_iters": cfg.adapt.refine_iters if cfg.adapt.refine_levels else None,
            "refine_lateral": cfg.adapt.refine_lateral if cfg.adapt.refine_levels else None,
            "refine_lateral_zero": cfg.adapt.refine_lateral_zero if cfg.adapt.refine_levels else None,
            "refine_distill": cfg.adapt.refine_distill if cfg.adapt.refine_levels else None,
            "refine_warp": cfg.adapt.refine_warp if cfg.adapt.refine_levels else None,
            "refine_prior_on": cfg.adapt.refine_prior_on if cfg.adapt.refine_levels else None,
            "refine_depth_flip": cfg.adapt.refine_depth_flip if cfg.adapt.refine_levels else None,
            "refine_mirror_pose": cfg.adapt.refine_mirror_pose if cfg.adapt.refine_levels else None,
            "refine_far_weight": cfg.adapt.refine_far_weight if cfg.adapt.refine_levels else None,
            "refine_tilt": cfg.adapt.refine_tilt if cfg.adapt.refine_levels else None,
            "refine_tilt_prior": cfg.adapt.refine_tilt_prior if cfg.adapt.refine_levels and cfg.adapt.refine_tilt else None,
            "refine_tilt_degree": cfg.adapt.refine_tilt_degree if cfg.adapt.refine_levels and cfg.adapt.refine_tilt else None,
            "ground_attitude": cfg.adapt.ground_attitude,
            "ground_gain": cfg.adapt.ground_gain if cfg.adapt.ground_attitude == "on" else None}


def _matcher(cfg: Config):
    """`window -> window` adding its pairs' `matches` / `match_weight` when the loss has an
    epipolar term (`loss.lambda_e > 0` in `run_time_config`, jaxvo/classical/correspondences.py);
    else the identity."""
    cfg = run_time_config(cfg)
    if cfg.loss.lambda_e <= 0:
        return lambda win: win
    from jaxvo.classical.correspondences import window_matches

    def matched(win: dict) -> dict:
        pts, w = window_matches(win["images"], win["K"], cfg.loss.epipolar_matches)
        return {**win, "matches": pts, "match_weight": w}

    return matched


def _step_input(win: dict, ref: _Reference | None = None) -> dict:
    """A window as the online step takes it: a batch of one; with `ref`, its `depth_ref`."""
    batch = {k: win[k][None] for k in ("images", "K", "matches", "match_weight") if k in win}
    return batch if ref is None else {**batch, "depth_ref": ref(batch)}


class _Reference:
    """The pretrained network stepped beside an adapting run (`adapt.depth_scale_anchor`,
    `make_reference_step`): theta_0 and the stream state of a frozen run, so that each window's
    `depth_ref` is the log geometric mean of the depth a frozen run gives its frames. `state` (the
    stream) is saved and restored with the run's."""

    def __init__(self, graphdef, cfg: Config, params, source_stats: dict):
        self.step = make_reference_step(graphdef, cfg)
        self.params = params
        self.state = init_reference_state(source_stats, cfg)

    def __call__(self, batch: dict):
        self.state, ref = self.step(self.params, self.state, batch["images"])
        return ref
