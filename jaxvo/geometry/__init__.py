"""Differentiable multi-view geometry: SE(3), pinhole camera, bilinear sampling, warping.

Submodules are imported lazily (PEP 562), so that the JAX-free `jaxvo.geometry.intrinsics`
can be used by the loaders without importing JAX.
"""

import importlib

_EXPORTS = {
    "backproject": "camera", "inverse_intrinsics": "camera", "pixel_grid": "camera", "project": "camera",
    "scale_intrinsics": "intrinsics",
    "area_downsample": "sampling", "bilinear_sample": "sampling",
    "compose": "se3", "euler_to_matrix": "se3", "from_rotation_translation": "se3", "inverse": "se3",
    "matrix_to_euler": "se3", "matrix_to_pose_vec": "se3", "pose_vec_to_matrix": "se3",
    "transform_points": "se3",
    "inverse_warp": "warp", "source_coords": "warp",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"jaxvo.geometry.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'jaxvo.geometry' has no attribute {name!r}")


def __dir__():
    return __all__
