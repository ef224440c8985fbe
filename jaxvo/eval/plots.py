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
        for name, result in curves.items():
            rows = [r for r in result["per_length"] if r["n_segments"] > 0]
            lengths = [r["length"] for r in rows]
            axes[1].plot(lengths, [r["t_err"] for r in rows], "o-", label=name)
            axes[2].plot(lengths, [r["r_err"] for r in rows], "o-", label=name)
        axes[1].set_ylabel("translation error [%]")
        axes[2].set_ylabel("rotation error [deg/100 m]")
        for a in axes[1:]:
            a.set_xlabel("path length [m]")
            a.grid(True, alpha=0.3)
            a.legend(loc="best", fontsize=8)
            a.set_ylim(bottom=0)
        axes[1].set_title("translation error vs segment length")
        axes[2].set_title("rotation error vs segment length")

    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = os.fspath(path)
    if os.path.dirname(path):
        os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=110)
    return path
