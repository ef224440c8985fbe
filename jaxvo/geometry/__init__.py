"""Differentiable multi-view geometry: SE(3), pinhole camera, bilinear sampling, warping."""

from jaxvo.geometry.camera import backproject, pixel_grid, project
from jaxvo.geometry.intrinsics import scale_intrinsics
from jaxvo.geometry.sampling import bilinear_sample
from jaxvo.geometry.se3 import (
    compose,
    euler_to_matrix,
    from_rotation_translation,
    inverse,
    matrix_to_euler,
    matrix_to_pose_vec,
    pose_vec_to_matrix,
    transform_points,
)
from jaxvo.geometry.warp import inverse_warp, source_coords

__all__ = [
    "backproject", "bilinear_sample", "compose", "euler_to_matrix", "from_rotation_translation",
    "inverse", "inverse_warp", "matrix_to_euler", "matrix_to_pose_vec", "pixel_grid",
    "pose_vec_to_matrix", "project", "scale_intrinsics", "source_coords", "transform_points",
]
