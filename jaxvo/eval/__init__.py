"""Trajectory evaluation in NumPy: the KITTI devkit and TUM RGB-D protocols, exactly.

No JAX here: evaluation runs outside `jit` on plain arrays. Poses are camera-to-world
`T_world_cam`, `(T, 4, 4)` float64. Plots (`jaxvo.eval.plots`) import matplotlib lazily and are
not re-exported, so importing this package does not import matplotlib.
"""

from jaxvo.eval.kitti import (
    KITTI_LENGTHS,
    KittiSegments,
    concat_segments,
    kitti_errors,
    kitti_scores,
    kitti_segments,
    trajectory_distances,
)
from jaxvo.eval.report import (
    align_estimate,
    evaluate,
    format_table,
    summary_line,
    to_json,
)
from jaxvo.eval.snippet import snippet_ate
from jaxvo.eval.trajectory import (
    ALIGN_MODES,
    Similarity,
    align,
    apply_similarity,
    fit_alignment,
    least_squares_scale,
    umeyama,
)
from jaxvo.eval.tum import RpePairs, ate_rmse, rpe, rpe_pairs
from jaxvo.poses.files import (
    FORMATS,
    Trajectory,
    TrajectoryWriter,
    detect_format,
    read_kitti,
    read_trajectory,
    read_tum,
    write_kitti,
    write_tum,
)

__all__ = [
    "ALIGN_MODES", "FORMATS", "KITTI_LENGTHS", "KittiSegments", "Similarity", "Trajectory",
    "TrajectoryWriter", "align", "align_estimate", "apply_similarity", "ate_rmse",
    "concat_segments", "detect_format", "evaluate", "fit_alignment",
    "format_table", "kitti_errors", "kitti_scores", "kitti_segments",
    "least_squares_scale", "read_kitti", "read_trajectory", "read_tum",
    "rpe", "rpe_pairs", "RpePairs",
    "snippet_ate", "summary_line",
    "to_json",
    "trajectory_distances", "umeyama", "write_kitti", "write_tum",
]
