"""One evaluation entry point for `jaxvo eval` and `jaxvo adapt`: metrics dict, table, JSON.

`evaluate` aligns the estimate (`trajectory.align`, the mode named in the result), then runs
the protocol of the input's benchmark:

- `fmt="kitti"` (frames associated by index): the KITTI devkit segment metric, ATE over all
  frames, and the legacy 5-frame snippet ATE.
- `fmt="tum"` (frames associated by stamp): TUM RPE over 1 s, ATE over the stamps associated
  within 0.02 s, and the legacy snippet ATE over those.

To reproduce the benchmarks' own tools: KITTI devkit with `align="none"` (or the equivalent
`6dof`); TUM `evaluate_rpe.py` with any rigid mode, `evaluate_ate.py` with `align="6dof"`.
"""

from __future__ import annotations

import json
import math

import numpy as np

from jaxvo.eval.kitti import KITTI_LENGTHS, kitti_errors, trajectory_distances
from jaxvo.eval.snippet import snippet_ate
from jaxvo.eval.stats import summary_stats
from jaxvo.eval.trajectory import ALIGN_MODES, apply_similarity
from jaxvo.eval.trajectory import align as align_poses
from jaxvo.eval.tum import ate_rmse, rpe
from jaxvo.poses.associate import associate
from jaxvo.poses.files import KITTI, TUM, Trajectory

ATE_MAX_DIFFERENCE = 0.02  # s, TUM's evaluate_ate.py default
RPE_DELTA = 1.0  # s, the paper's Table 4 (evaluate_rpe.py --fixed_delta --delta 1)


def _as_trajectory(x, name: str) -> Trajectory:
    """Accepts a `Trajectory` or a `(T, 4, 4)` array of poses."""
    if isinstance(x, Trajectory):
        poses, stamps = x.poses, x.stamps
    else:
        poses, stamps = x, None
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise ValueError(f"{name} poses must have shape (T, 4, 4), got {poses.shape}")
    if stamps is not None:
        stamps = np.asarray(stamps, dtype=np.float64)
        if stamps.shape != (len(poses),):
            raise ValueError(f"{name}: {len(stamps)} stamps for {len(poses)} poses")
    return Trajectory(poses, stamps)


def _protocol_kitti(lengths: tuple[float, ...], standard: bool) -> str:
    """Names the KITTI protocol, flagging non-standard segment lengths."""
    text = ", ".join(f"{L:g}" for L in lengths)
    if standard:
        return f"KITTI devkit segment metric (lengths {text} m, a start every 10 frames)"
    return (f"KITTI devkit segment metric with NON-STANDARD lengths ({text} m, a start every "
            "10 frames): not comparable with published KITTI numbers")


def evaluate(gt, est, *, fmt: str | None, align: str = "scale",
             lengths: tuple[float, ...] | None = None) -> dict:
    """Evaluates an estimated trajectory against ground truth with a named protocol.

    Args:
      gt: ground truth, a `Trajectory` or `(N, 4, 4)` camera-to-world poses.
      est: estimate, a `Trajectory` or `(M, 4, 4)` poses.
      fmt: `"kitti"` (associate by index; `N == M`), `"tum"` (associate by stamp; both need
        stamps) or None (TUM when both have stamps, else KITTI).
      align: alignment mode, one of `ALIGN_MODES`; `"scale"` for monocular estimates.
      lengths: KITTI segment lengths in m (None: the devkit's 100..800); other lengths are
        labelled non-standard in `protocol`.

    Returns:
      A JSON-ready dict (NaN where a metric has no data; see `to_json`). Always: `format`,
      `protocol`, `align`, `scale`, `ate_rmse` (m) and `ate_{mean,median,std,min,max}`,
      `ate5_legacy_mean`/`_std` (SfMLearner's snippet ATE, labelled), `ate5_rmse_mean`,
      `n_snippets`, `warnings` (list of str). KITTI: `t_err` (%), `r_err` (deg / 100 m),
      `n_segments`, `per_length`, `lengths`, `lengths_standard`, `n_poses`. TUM:
      `rpe_trans_rmse` (m/s), `rpe_rot_rmse` (deg/s) and their mean/median/std/min/max,
      `n_pairs`, `n_matched` (ATE stamps), `n_poses_gt`, `n_poses_est`.
    """
    if align not in ALIGN_MODES:
        raise ValueError(f"unknown alignment mode {align!r} (expected one of {ALIGN_MODES})")
    gt, est = _as_trajectory(gt, "ground truth"), _as_trajectory(est, "estimate")
    if fmt is None:
        fmt = TUM if gt.stamps is not None and est.stamps is not None else KITTI
    if fmt == KITTI:
        return _evaluate_kitti(gt.poses, est.poses, align, lengths)
    if fmt == TUM:
        if gt.stamps is None or est.stamps is None:
            raise ValueError("TUM evaluation needs stamps for both trajectories")
        return _evaluate_tum(gt, est, align)
    raise ValueError(f"unknown format {fmt!r} (expected 'kitti' or 'tum')")


def _associate_tum(gt: Trajectory, est: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """ATE association of stamps, with a clear error when (almost) nothing matches."""
    ia, ib = associate(gt.stamps, est.stamps, max_dt=ATE_MAX_DIFFERENCE).T
    if len(ia) < 3:
        raise ValueError(
            f"only {len(ia)} estimate stamp(s) lie within {ATE_MAX_DIFFERENCE} s of a "
            "ground-truth stamp (need 3): are these the right files?"
        )
    return ia, ib


def align_estimate(gt, est, *, fmt: str | None, align: str = "scale"):
    """The estimate aligned as `evaluate` aligns it (for plots and saved trajectories).

    Args:
      gt: ground truth, a `Trajectory` or `(N, 4, 4)` poses.
      est: estimate, a `Trajectory` or `(M, 4, 4)` poses.
      fmt: `"kitti"`, `"tum"` or None, as in `evaluate`.
      align: alignment mode, one of `ALIGN_MODES`.

    Returns:
      `(aligned (M, 4, 4) poses, Similarity)`.
    """
    gt, est = _as_trajectory(gt, "ground truth"), _as_trajectory(est, "estimate")
    if fmt is None:
        fmt = TUM if gt.stamps is not None and est.stamps is not None else KITTI
    if fmt == TUM:
        if gt.stamps is None or est.stamps is None:
            raise ValueError("TUM evaluation needs stamps for both trajectories")
        ia, ib = _associate_tum(gt, est)
        _, sim = align_poses(est.poses[ib], gt.poses[ia], align)
        return apply_similarity(est.poses, sim), sim
    if len(gt.poses) != len(est.poses):
        raise ValueError(
            f"ground truth has {len(gt.poses)} poses but the estimate has {len(est.poses)}: "
            "KITTI-format trajectories are associated by index and must have equal length"
        )
    return align_poses(est.poses, gt.poses, align)


def _common(gt_pos, est_aligned_pos, gt_poses, est_poses, align, sim) -> dict:
    """ATE and legacy snippet ATE on associated poses, plus the alignment's description."""
    err = np.linalg.norm(est_aligned_pos - gt_pos, axis=1)
    out = {"align": align, "scale": float(sim.scale)}
    stats = summary_stats(err, "ate")
    stats["ate_rmse"] = ate_rmse(gt_pos, est_aligned_pos)
    out.update(stats)
    out.update(snippet_ate(gt_poses, est_poses))
    out["ate5_protocol"] = ("LEGACY SfMLearner 5-frame snippet ATE (per-snippet scale, RMSE "
                            "divided by sqrt(5) again); for comparison with that family only")
    return out


def _evaluate_kitti(gt, est, align, lengths) -> dict:
    """KITTI-format evaluation (index association)."""
    if len(gt) != len(est):
        raise ValueError(
            f"ground truth has {len(gt)} poses but the estimate has {len(est)}: "
            "KITTI-format trajectories are associated by index and must have equal length"
        )
    if len(gt) < 3:
        raise ValueError(f"a trajectory needs at least 3 poses, got {len(gt)}")
    standard = lengths is None or tuple(float(L) for L in lengths) == KITTI_LENGTHS
    lengths = KITTI_LENGTHS if lengths is None else tuple(float(L) for L in lengths)
    if not lengths or min(lengths) <= 0:
        raise ValueError(f"segment lengths must be positive, got {list(lengths)}")
    aligned, sim = align_poses(est, gt, align)
    out = {"format": KITTI, "protocol": _protocol_kitti(lengths, standard)}
    out.update(kitti_errors(gt, aligned, lengths))
    out.update({"lengths": list(lengths), "lengths_standard": standard, "n_poses": len(gt)})
    out.update(_common(gt[:, :3, 3], aligned[:, :3, 3], gt, aligned, align, sim))
    warnings = []
    if out["n_segments"] == 0:
        path = trajectory_distances(gt)[-1]
        warnings.append(
            f"no segment: the ground-truth path ({path:.1f} m) is not longer than the "
            f"shortest segment length ({min(lengths):g} m), so t_err and r_err are NaN; "
            "pass shorter --lengths for short sequences (results are then non-standard)"
        )
    out["warnings"] = warnings
    return out


def _evaluate_tum(gt: Trajectory, est: Trajectory, align) -> dict:
    """TUM-format evaluation (stamp association)."""
    ia, ib = _associate_tum(gt, est)
    # Fit on the associated poses, apply to every estimated pose (RPE uses all stamps).
    _, sim = align_poses(est.poses[ib], gt.poses[ia], align)
    aligned = apply_similarity(est.poses, sim)
    out = {"format": TUM,
           "protocol": (f"TUM RGB-D: RPE with fixed delta {RPE_DELTA:g} s (evaluate_rpe.py "
                        f"--fixed_delta), ATE over stamps associated within "
                        f"{ATE_MAX_DIFFERENCE} s (evaluate_ate.py)")}
    out.update(rpe(gt.stamps, gt.poses, est.stamps, aligned, delta=RPE_DELTA))
    out.update({"n_matched": int(len(ia)), "n_poses_gt": len(gt.poses),
                "n_poses_est": len(est.poses)})
    out.update(_common(gt.poses[ia, :3, 3], aligned[ib, :3, 3], gt.poses[ia], aligned[ib],
                       align, sim))
    warnings = []
    if out["n_pairs"] == 0:
        warnings.append(f"no RPE pair: the estimate spans less than {RPE_DELTA:g} s with "
                        "ground truth at both ends, so the RPE values are NaN")
    out["warnings"] = warnings
    return out


def _nan_to_none(x):
    """Replaces float NaN/inf (not valid JSON) with None, recursively."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _nan_to_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_nan_to_none(v) for v in x]
    return x


def to_json(result: dict, **kwargs) -> str:
    """Strict JSON text of an `evaluate` result: NaN (no data) becomes `null`."""
    return json.dumps(_nan_to_none(result), allow_nan=False, **kwargs)


def _f(x, digits: int = 4) -> str:
    """Formats a float for the table, 'nan' when missing."""
    return "nan" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def summary_line(result: dict) -> str:
    """The headline numbers of an `evaluate` result on one line (plot titles, logs)."""
    if result["format"] == KITTI:
        head = (f"t_err {_f(result['t_err'], 3)} %, r_err {_f(result['r_err'], 3)} deg/100 m "
                f"({result['n_segments']} segments)")
        if not result["lengths_standard"]:
            head += ", NON-STANDARD lengths"
    else:
        head = (f"RPE {_f(result['rpe_trans_rmse'])} m/s, {_f(result['rpe_rot_rmse'], 3)} "
                f"deg/s; ATE {_f(result['ate_rmse'])} m")
    return f"{head}; align {result['align']} (scale {result['scale']:.4g})"


def format_table(result: dict) -> str:
    """Readable multi-line table of an `evaluate` result.

    Args:
      result: dict from `evaluate`.

    Returns:
      The table as text (no trailing newline).
    """
    lines = [f"protocol : {result['protocol']}",
             f"align    : {result['align']} (scale {result['scale']:.6g})"]
    if result["format"] == KITTI:
        lines += [
            f"t_err    : {_f(result['t_err'])} %   over {result['n_segments']} segments",
            f"r_err    : {_f(result['r_err'])} deg/100m",
            "",
            f"{'length [m]':>10} {'t_err [%]':>10} {'r_err [deg/100m]':>17} {'segments':>9}",
        ]
        for row in result["per_length"]:
            lines.append(f"{row['length']:>10g} {_f(row['t_err']):>10} {_f(row['r_err']):>17} "
                         f"{row['n_segments']:>9d}")
        lines.append("")
    else:
        lines += [
            f"RPE trans: rmse {_f(result['rpe_trans_rmse'])}  mean {_f(result['rpe_trans_mean'])}"
            f"  median {_f(result['rpe_trans_median'])} m/s   over {result['n_pairs']} pairs",
            f"RPE rot  : rmse {_f(result['rpe_rot_rmse'])}  mean {_f(result['rpe_rot_mean'])}"
            f"  median {_f(result['rpe_rot_median'])} deg/s",
        ]
    n = result.get("n_matched", result.get("n_poses"))
    lines += [
        f"ATE      : rmse {_f(result['ate_rmse'])} m   over {n} poses",
        f"ATE-5 (LEGACY SfMLearner snippet protocol): {_f(result['ate5_legacy_mean'])} "
        f"+- {_f(result['ate5_legacy_std'])} m   (true snippet RMSE "
        f"{_f(result['ate5_rmse_mean'])} m, {result['n_snippets']} snippets)",
    ]
    lines += [f"warning  : {w}" for w in result["warnings"]]
    return "\n".join(lines)
