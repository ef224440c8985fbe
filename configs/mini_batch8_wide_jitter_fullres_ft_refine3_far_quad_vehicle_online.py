"""The `mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_online` config: the model
shipped from the twelfth session to the fourteenth, which shipped it with the depth's scale
anchored to the frozen network's in the updates' loss
(`configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_online.py`; the same
weights; `git show 89e083b:jaxvo/pretrained/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_online-town_sunny.npz`
is this file, `--set adapt.depth_scale_anchor=0.0` on the shipped one runs the same). Its three-level pose refinement with the near pixels weighted down and a quadratic
correction of the depth's logarithm estimated with the pose
(`configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_online.py`) uses the vehicle's
motion model on KITTI-layout sequences (`adapt.refine_lateral_zero = "kitti"`; issue 12, twelfth
session): each pose is refined from the network's with its lateral translation set to zero,
which the refinement keeps. Online adaptation trades yaw for a sideways step (the adapted
network's lateral translation grows 2-12x the true one per degree of yaw in the turns), and a
refinement that kept the network's lateral translation kept the trade. TUM sequences, image
folders and videos (a handheld camera moves sideways) are refined as before; `--set
adapt.refine_lateral_zero=on|off` chooses for any sequence.

The weights, the losses and the updates are the shipped weights'; only the written poses change.
Its measurements are in jaxvo/pretrained/README.md ("The vehicle's motion model").

Run:
    jaxvo adapt --seq 09 --data ~/.cache/jaxvo/synth/town_fog-seed0-64x192-n600-r1 \\
        --ckpt pretrained:mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online-town_sunny.npz --online meta \\
        --set adapt.ground_attitude=off --set adapt.depth_scale_anchor=0.0
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_online.py"),
                          "mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_online",
                          ["adapt.refine_lateral_zero=kitti"])
