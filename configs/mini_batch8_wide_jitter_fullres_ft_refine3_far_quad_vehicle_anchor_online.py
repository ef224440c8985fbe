"""The `mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_online` config: the
model shipped in the fourteenth and fifteenth sessions, shipped since with the road attitude
filter (`configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online.py`;
the same weights and updates, `--set adapt.ground_attitude=off` on the shipped file runs this
one; `git show 27c6f9c:jaxvo/pretrained/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_online-town_sunny.npz`
is this file). The refinement and the vehicle's motion model of
`configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_online.py`, with the online
updates' loss pulling each depth map's scale toward the frozen network's depth of the same frames
(`adapt.depth_scale_anchor = 0.1`; issue 12, fourteenth session).

Monocular view synthesis cannot see a common scale of depth and translation, and without the
pull the adapted depth's scale follows PoseNet's speed prior: where photo 13's car slows to half
its speed (frames 240-300) the adapted depth grows 1.54x the frozen one's and the refined step
with it. A single image's depth does not see the speed, so the pretrained network's is the
reference: the run steps the frozen network beside the adapting one (the `none` rule with its
own stream state) and adds `0.1 mean (log g - log g_frozen)^2` over each window's depth maps (g a
map's geometric mean) to the updates' loss. The weights are the shipped weights of the files
before it; only the updates' loss changes, so `--set adapt.depth_scale_anchor=0.0` on this file
runs the model shipped before it.

Measured on the 12 driving sequences (jaxvo/pretrained/README.md, "The depth's scale anchored
to the frozen network's"): meta online mean t_err / r_err 5.80 / 3.53 against 6.22 / 3.50 without
the pull, depth abs rel 0.278 against 0.290 (r_err 3.49 against 3.48 with the rotations kept on
SO(3), `jaxvo.geometry.se3.nearest_rigid`).

Run:
    jaxvo adapt --seq 09 --data ~/.cache/jaxvo/synth/town_fog-seed0-64x192-n600-r1 \\
        --ckpt pretrained:mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online-town_sunny.npz --online meta \\
        --set adapt.ground_attitude=off
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_online.py"),
                          "mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_online",
                          ["adapt.depth_scale_anchor=0.1"])
