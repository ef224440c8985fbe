"""The `mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_loss_heldscale_online` config:
the shipped model's refinement and vehicle's motion model
(`configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_online.py`) with two
changes to the online updates' loss (issue 12, thirteenth session):

- the vehicle's motion model in the view synthesis too (`adapt.loss_lateral_zero = "kitti"`):
  on KITTI-layout sequences every pair of the updates warps with the network's pose without its
  sideways step, so the updates cannot learn a sideways step for a turn;
- the depth's scale held (`adapt.hold_depth_scale`): the updates may change each depth map's
  shape but not its overall scale. Without it the adapted depth's scale follows PoseNet's speed
  prior (when the car slows, the depth grows with the network's too-long step, and the
  refinement, which holds that depth, keeps the step: photo 13's frames 240-300, step 1.49x).

Not shipped: over the 12 driving sequences meta online is better in t_err on 8, but its mean is
6.36 / 3.83 against the shipped 6.22 / 3.50, and indoors it is worse (jaxvo/pretrained/README.md,
"The vehicle's motion model and the depth's scale in the adaptation's loss"). The weights are the
shipped weights; `--set adapt.loss_lateral_zero=kitti --set adapt.hold_depth_scale=True` on the
shipped file runs the same.

Run:
    jaxvo adapt --seq 09 --data ~/.cache/jaxvo/synth/town_fog-seed0-64x192-n600-r1 \\
        --ckpt pretrained:mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online-town_sunny.npz --online meta \\
        --set adapt.ground_attitude=off --set adapt.depth_scale_anchor=0.0 \\
        --set adapt.loss_lateral_zero=kitti --set adapt.hold_depth_scale=True
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_online.py"),
                          "mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_loss_heldscale_online",
                          ["adapt.loss_lateral_zero=kitti", "adapt.hold_depth_scale=True"])
