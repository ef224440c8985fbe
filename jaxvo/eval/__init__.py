"""Trajectory evaluation in NumPy: the KITTI devkit and TUM RGB-D protocols, exactly.

No JAX here: evaluation runs outside `jit` on plain arrays. Poses are camera-to-world
`T_world_cam`, `(T, 4, 4)` float64. Plots (`jaxvo.eval.plots`) import matplotlib lazily and are
not re-exported, so importing this package does not import matplotlib.
"""

from jaxvo.eval.formats import (
    FORMATS,
    Trajectory,
    TrajectoryWriter,
    detect_format,
    quat_to_rotation,
    read_kitti,
    read_trajectory,
    read_tum,
    rotation_to_quat,
    write_kitti,
    write_tum,
)
from jaxvo.eval.metrics import (
    KITTI_LENGTHS,
    KittiSegments,
    RpePairs,
    associate,
    ate_rmse,
    concat_segments,
    kitti_errors,
    kitti_scores,
    kitti_segments,
    rotation_angle,
    rpe,
    rpe_pairs,
    snippet_ate,
    trajectory_distances,
)
from jaxvo.eval.report import align_estimate, evaluate, format_table, summary_line, to_json
from jaxvo.eval.trajectory import (
    ALIGN_MODES,
    Similarity,
    align,
    apply_similarity,
    chain_relative,
    fit_alignment,
    inverse,
    least_squares_scale,
    relative_poses,
    umeyama,
)

__all__ = [
    "ALIGN_MODES", "FORMATS", "KITTI_LENGTHS", "KittiSegments", "Similarity", "Trajectory",
    "TrajectoryWriter", "align", "align_estimate", "apply_similarity", "associate", "ate_rmse",
    "chain_relative", "concat_segments", "detect_format", "evaluate", "fit_alignment",
    "format_table", "inverse", "kitti_errors", "kitti_scores", "kitti_segments",
    "least_squares_scale", "quat_to_rotation", "read_kitti", "read_trajectory", "read_tum",
    "relative_poses", "rotation_angle", "rotation_to_quat", "rpe", "rpe_pairs", "RpePairs",
    "snippet_ate", "summary_line",
    "to_json",
    "trajectory_distances", "umeyama", "write_kitti", "write_tum",
]
