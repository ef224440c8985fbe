"""The `mini_batch8_wide_jitter_fullres_ft_refine3_far_tilt_online` config: the model shipped in
the eleventh session (since the twelfth, its quadratic variant with the vehicle's motion model
`configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_online.py` is shipped). Its
three-level pose refinement with the near pixels weighted down
(`configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_online.py`) also estimates the tilt of
the depth it holds, `D exp(cx x + cy y)` across and down the image, with the pose
(`adapt.refine_tilt`, prior weight `adapt.refine_tilt_prior = 1e-6` per residual;
jaxvo/geometry/refine.py `depth_tilt`; issue 12, eleventh session): the network's depth errors
have a left-right tilt that follows the turns, and a refinement that holds that depth fixed
turns it into yaw.

The weights, the losses and the updates are the shipped weights'; only the written poses change.
Its measurements are in jaxvo/pretrained/README.md ("The depth's tilt").

Run:
    jaxvo adapt --seq 09 --data ~/.cache/jaxvo/synth/town_fog-seed0-64x192-n600-r1 \\
        --ckpt pretrained:mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online-town_sunny.npz --online meta \\
        --set adapt.ground_attitude=off --set adapt.depth_scale_anchor=0.0 \\
        --set adapt.refine_tilt_degree=1 --set adapt.refine_lateral_zero=off
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_ft_refine3_far_online.py"),
                          "mini_batch8_wide_jitter_fullres_ft_refine3_far_tilt_online",
                          ["adapt.refine_tilt=True", "adapt.refine_tilt_prior=1e-6"])
