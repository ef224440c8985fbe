"""The `mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_online` config: the shipped model's
refinement without the vehicle's motion model (shipped as
`configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_online.py`). Its
three-level pose refinement with the near pixels weighted down and the depth's tilt estimated
with the pose (`configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_tilt_online.py`) fits a quadratic log-depth correction instead of a plane, `D exp(cx x + cy y + cxx x^2 + cxy x y
+ cyy y^2)` (`adapt.refine_tilt_degree = 2`, same prior 1e-6 per residual; jaxvo/geometry/refine.py
`tilt_basis`; issue 12, twelfth session): the network's depth errors bend across the road as
well as tilt.

The weights, the losses and the updates are the shipped weights'; only the written poses change.
Its measurements are in jaxvo/pretrained/README.md ("The depth's tilt").

Run:
    jaxvo adapt --seq 09 --data ~/.cache/jaxvo/synth/town_fog-seed0-64x192-n600-r1 \\
        --ckpt pretrained:mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online-town_sunny.npz --online meta \\
        --set adapt.ground_attitude=off --set adapt.depth_scale_anchor=0.0 \\
        --set adapt.refine_lateral_zero=off
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_ft_refine3_far_tilt_online.py"),
                          "mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_online",
                          ["adapt.refine_tilt_degree=2"])
