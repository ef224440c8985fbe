"""Evaluation plots: top-down trajectories and the KITTI devkit's error-vs-length curves.

Matplotlib is imported lazily, inside the functions, and drawn through its Agg canvas on a bare
`Figure` (no pyplot, no global backend switch), so this module costs nothing to import and
works headless.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

_GT_STYLE = {"color": "black", "linewidth": 1.6, "label": "ground truth"}


def top_down_axes(positions: np.ndarray) -> tuple[int, int]:
    """The two axes of a top-down view: drop the axis along which the trajectory moves least.

    For KITTI (camera y points down) this gives (x, z), the devkit's view; for TUM's motion
    capture frame (z up) it gives (x, y).

    Args:
      positions: `(T, 3)` ground-truth positions.

    Returns:
      `(horizontal_axis, vertical_axis)` indices, increasing.
    """
    extent = np.ptp(np.asarray(positions, dtype=np.float64), axis=0)
    drop = int(np.argmin(extent))
    keep = [a for a in range(3) if a != drop]
    return keep[0], keep[1]


def _named(estimates) -> dict[str, np.ndarray]:
    """Normalises one array or a mapping of arrays to `{name: (T, 4, 4) poses}`."""
    if isinstance(estimates, Mapping):
        return {str(k): np.asarray(v, dtype=np.float64) for k, v in estimates.items()}
    return {"estimate": np.asarray(estimates, dtype=np.float64)}


def plot_evaluation(
    path: str | os.PathLike,
    gt: np.ndarray,
    estimates,
    *,
    results=None,
    title: str | None = None,
) -> str:
    """Writes a PNG: trajectories seen from above and, for KITTI results, errors vs length.

    Args:
      path: output `.png` file (its folder is created).
      gt: `(T, 4, 4)` ground-truth poses.
      estimates: `(T', 4, 4)` aligned estimated poses, or a mapping `{name: poses}` to draw
        several (for example the three modes of the demo) against the same ground truth.
      results: optional `evaluate` result, or mapping `{name: result}` with the names of
        `estimates`; KITTI results add the devkit's translation and rotation error against
        segment length.
      title: figure title.

    Returns:
      The path written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    named = _named(estimates)
    if results is None:
        results = {}
    elif "format" in results:  # one `evaluate` result, for the only (or first) estimate
        results = {next(iter(named)): results}
    curves = {k: r for k, r in results.items() if r.get("format") == "kitti"}

    n_panels = 3 if curves else 1
    fig = Figure(figsize=(6.0 * n_panels if curves else 7.0, 5.5))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, n_panels, squeeze=False)[0]

    gt = np.asarray(gt, dtype=np.float64)
    h, v = top_down_axes(gt[:, :3, 3])
    ax = axes[0]
    ax.plot(gt[:, h, 3], gt[:, v, 3], **_GT_STYLE)
    for name, poses in named.items():
        ax.plot(poses[:, h, 3], poses[:, v, 3], linewidth=1.2, label=name)
    ax.plot(gt[0, h, 3], gt[0, v, 3], "ks", markersize=6, label="start")
    ax.set_xlabel(f"{'xyz'[h]} [m]")
    ax.set_ylabel(f"{'xyz'[v]} [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title("trajectory, seen from above")

    if curves:
        _kitti_error_curves(axes[1], axes[2], curves)

    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path, dpi=110)


def _save(fig, path, dpi: int) -> str:
    """Saves a figure as PNG (its folder is created); returns the path."""
    path = os.fspath(path)
    if os.path.dirname(path):
        os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def _kitti_error_curves(ax_t, ax_r, curves: Mapping[str, dict]) -> None:
    """The KITTI devkit's error plots: mean t_err and r_err per segment length.

    Args:
      ax_t, ax_r: axes for translation (%) and rotation (deg / 100 m).
      curves: `{name: KITTI evaluate result}`; lengths without a segment are left out.
    """
    for name, result in curves.items():
        rows = [r for r in result["per_length"] if r["n_segments"] > 0]
        lengths = [r["length"] for r in rows]
        ax_t.plot(lengths, [r["t_err"] for r in rows], "o-", label=name)
        ax_r.plot(lengths, [r["r_err"] for r in rows], "o-", label=name)
    ax_t.set_ylabel("translation error [%]")
    ax_r.set_ylabel("rotation error [deg/100 m]")
    for a in (ax_t, ax_r):
        a.set_xlabel("path length [m]")
        a.grid(True, alpha=0.3)
        a.legend(loc="best", fontsize=8)
        a.set_ylim(bottom=0)
    ax_t.set_title("translation error vs segment length")
    ax_r.set_title("rotation error vs segment length")



# --------------------------------------------------------------------------------------------
# The pictures of one run (`jaxvo adapt`, `jaxvo baseline`): trajectory.png and errors.png.

TRAJECTORY_PNG = "trajectory.png"
ERRORS_PNG = "errors.png"
PICTURE_DPI = 100
TRAJECTORY_SIZE_PX = (1200, 500)  # (width, height) of trajectory.png
ERRORS_SIZE_PX = (1200, 450)  # (width, height) of errors.png
_EST_STYLE = {"color": "tab:blue", "linewidth": 1.2}

# Top view (horizontal, vertical axis), height axis and its sign, per frame of the drawing.
# KITTI ground truth is the first camera's frame (x right, y down, z forward); so is any
# estimate drawn without ground truth. TUM ground truth is the motion-capture frame, z up.
_LAYOUTS = {
    "kitti": (0, 2, 1, -1.0),
    "camera": (0, 2, 1, -1.0),
    "tum": (0, 1, 2, 1.0),
}


def _figure(size_px: tuple[int, int], n_panels: int):
    """A bare Agg figure of exactly `size_px` pixels at `PICTURE_DPI`, with `n_panels` axes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size_px[0] / PICTURE_DPI, size_px[1] / PICTURE_DPI))
    FigureCanvasAgg(fig)
    return fig, fig.subplots(1, n_panels, squeeze=False)[0]


def _poses_and_stamps(x, name: str):
    """`(poses (T, 4, 4), stamps (T,) or None)` of a `Trajectory` or an array of poses."""
    from jaxvo.poses.files import Trajectory

    if isinstance(x, Trajectory):
        poses, stamps = x.poses, x.stamps
    else:
        poses, stamps = x, None
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4) or len(poses) < 2:
        raise ValueError(f"{name}: expected (T >= 2, 4, 4) poses, got shape {poses.shape}")
    return poses, None if stamps is None else np.asarray(stamps, dtype=np.float64)


def run_pictures(
    out_dir: str | os.PathLike,
    gt,
    est,
    result: dict | None = None,
    fmt: str = "kitti",
    *,
    title: str | None = None,
) -> dict:
    """Writes `trajectory.png` and, with ground truth, `errors.png` for one run.

    `trajectory.png` (`TRAJECTORY_SIZE_PX`): the estimate, aligned as the evaluation aligns
    it, against the ground truth: KITTI (`fmt="kitti"`) a top view x-z and the height `-y`
    over the distance travelled along the ground truth; TUM (`fmt="tum"`) a top view x-y and
    the height z over time. Without ground truth (or when the estimate cannot be aligned) the
    estimate alone, in its first camera's frame (top view x-z, height `-y` over its own path
    length), in its own units.

    `errors.png` (`ERRORS_SIZE_PX`), with ground truth only: KITTI, the devkit's mean t_err (%)
    and r_err (deg / 100 m) per segment length (`result["per_length"]`, so the numbers of
    metrics.json), with the means over all segments dashed; TUM, the translational (m/s) and
    rotational (deg/s) RPE of every pair of `rpe_pairs` over time, with their RMSE dashed.

    Args:
      out_dir: the run's output directory (created).
      gt: ground truth, a `Trajectory` or `(N, 4, 4)` poses, or None. TUM needs stamps.
      est: the estimate, a `Trajectory` or `(M, 4, 4)` poses as written by the run (not
        aligned). TUM needs stamps.
      result: the run's `evaluate` result (metrics.json's `eval`); None evaluates here with
        `evaluate(gt, est, fmt=fmt, align="scale")` and the devkit's lengths.
      fmt: `"kitti"` (frames associated by index) or `"tum"` (by stamp).
      title: figure titles' first line (e.g. the sequence and mode); the evaluation's
        `summary_line` is added below it.

    Returns:
      dict: `trajectory` (path), `errors` (path or None), `note` (why errors.png was not
      drawn, or None).
    """
    from jaxvo.eval.kitti import trajectory_distances
    from jaxvo.eval.report import RPE_DELTA, align_estimate, evaluate, summary_line
    from jaxvo.eval.tum import rpe_pairs

    if fmt not in ("kitti", "tum"):
        raise ValueError(f"unknown format {fmt!r} (expected 'kitti' or 'tum')")
    out_dir = os.fspath(out_dir)
    est_poses, est_stamps = _poses_and_stamps(est, "estimate")
    if fmt == "tum" and est_stamps is None:
        raise ValueError("TUM pictures need the estimate's stamps")
    note = None
    aligned = None
    if gt is None:
        note = "no ground truth: the estimate alone, errors.png not drawn"
    else:
        gt_poses, gt_stamps = _poses_and_stamps(gt, "ground truth")
        if fmt == "tum" and gt_stamps is None:
            raise ValueError("TUM pictures need the ground truth's stamps")
        try:
            if result is None:
                result = evaluate(gt, est, fmt=fmt, align="scale")
            aligned, _ = align_estimate(gt, est, fmt=fmt, align=result["align"])
        except ValueError as e:  # e.g. an estimate that never moves has no scale
            note = f"not evaluated ({e}): the estimate alone, errors.png not drawn"
    heading = "\n".join(x for x in (title, summary_line(result) if aligned is not None else note) if x)

    # trajectory.png
    fig, (top, side) = _figure(TRAJECTORY_SIZE_PX, 2)
    if aligned is not None:
        h, v, up, sign = _LAYOUTS[fmt]
        unit = "m"
        if fmt == "kitti":
            along_gt = along_est = trajectory_distances(gt_poses)
            along_label = "distance along ground truth [m]"
        else:
            t0 = min(gt_stamps[0], est_stamps[0])
            along_gt, along_est = gt_stamps - t0, est_stamps - t0
            along_label = "time [s]"
        for ax, x_gt, x_est in ((top, gt_poses[:, h, 3], aligned[:, h, 3]),
                                (side, along_gt, along_est)):
            y_gt = gt_poses[:, v, 3] if ax is top else sign * gt_poses[:, up, 3]
            y_est = aligned[:, v, 3] if ax is top else sign * aligned[:, up, 3]
            ax.plot(x_gt, y_gt, **_GT_STYLE)
            ax.plot(x_est, y_est, label=f"estimate (align {result['align']}, "
                    f"scale {result['scale']:.4g})", **_EST_STYLE)
        start = (gt_poses[0, h, 3], gt_poses[0, v, 3])
    else:
        h, v, up, sign = _LAYOUTS["camera"]
        unit = "estimate's units"
        top.plot(est_poses[:, h, 3], est_poses[:, v, 3], label="estimate (not aligned)", **_EST_STYLE)
        side.plot(trajectory_distances(est_poses), sign * est_poses[:, up, 3],
                  label="estimate (not aligned)", **_EST_STYLE)
        along_label = f"path length of the estimate [{unit}]"
        start = (est_poses[0, h, 3], est_poses[0, v, 3])
    top.plot(*start, "ks", markersize=6, label="start")
    top.set_xlabel(f"{'xyz'[h]} [{unit}]")
    top.set_ylabel(f"{'xyz'[v]} [{unit}]")
    top.set_aspect("equal", adjustable="datalim")
    top.set_title("top view")
    side.set_xlabel(along_label)
    side.set_ylabel(f"height {'-' if sign < 0 else ''}{'xyz'[up]} [{unit}]")
    side.set_title("height")
    for ax in (top, side):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    if heading:
        fig.suptitle(heading, fontsize=10)
    fig.tight_layout()
    written = {"trajectory": _save(fig, os.path.join(out_dir, TRAJECTORY_PNG), PICTURE_DPI),
               "errors": None, "note": note}
    if aligned is None:
        return written

    # errors.png
    fig, (ax_a, ax_b) = _figure(ERRORS_SIZE_PX, 2)
    if fmt == "kitti":
        _kitti_error_curves(ax_a, ax_b, {"mean per length": result})
        n = result["n_segments"]
        ax_a.axhline(result["t_err"], color="gray", linestyle="--",
                     label=f"mean over all {n} segments: {result['t_err']:.3g} %")
        ax_b.axhline(result["r_err"], color="gray", linestyle="--",
                     label=f"mean over all {n} segments: {result['r_err']:.3g} deg/100 m")
        if not result.get("lengths_standard", True):
            for ax in (ax_a, ax_b):
                ax.set_title(ax.get_title() + " (NON-STANDARD lengths)")
    else:
        delta = float(result.get("rpe_delta", RPE_DELTA))
        pairs = rpe_pairs(gt_stamps, gt_poses, est_stamps, aligned, delta=delta)
        order = np.argsort(est_stamps[pairs.first])
        t = est_stamps[pairs.first][order] - min(gt_stamps[0], est_stamps[0])
        per = f"{delta:g} s" if delta != 1.0 else "s"
        for ax, err, unit_e, what in ((ax_a, pairs.trans[order], f"m/{per}", "translational"),
                                      (ax_b, np.degrees(pairs.rot[order]), f"deg/{per}", "rotational")):
            ax.plot(t, err, ".", markersize=2.5, color="tab:blue",
                    label=f"{len(err)} pairs, {delta:g} s apart")
            if len(err):
                rmse = float(np.sqrt(np.mean(err * err)))
                ax.axhline(rmse, color="gray", linestyle="--", label=f"RMSE {rmse:.3g} {unit_e}")
            ax.set_xlabel("time of the pair's first pose [s]")
            ax.set_ylabel(f"{what} RPE [{unit_e}]")
            ax.set_title(f"{what} relative pose error over time")
            ax.set_ylim(bottom=0)
            ax.grid(True, alpha=0.3)
    for ax in (ax_a, ax_b):
        ax.legend(loc="best", fontsize=8)
    if heading:
        fig.suptitle(heading, fontsize=10)
    fig.tight_layout()
    written["errors"] = _save(fig, os.path.join(out_dir, ERRORS_PNG), PICTURE_DPI)
    return written
