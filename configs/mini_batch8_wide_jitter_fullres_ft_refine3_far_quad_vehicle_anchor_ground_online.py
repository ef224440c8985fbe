"""The `mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online` config:
the shipped model. The refinement, the vehicle's motion model and the depth scale anchor of
`configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_online.py`, with the
road attitude filter on KITTI-layout sequences (`adapt.ground_attitude = "kitti"`,
`adapt.ground_gain = 0.02`; issue 12, fifteenth session; jaxvo/poses/ground.py).

On the 12 driving sequences most of r_err is a slow drift of pitch (town_fog 10: 12-23 deg of
accumulated pitch over 600 frames, the frozen network's too), which no relative pose sees. The
road in the bottom of each frame's depth does: each written pose's up is turned 2 % of the way
toward the normal of the road plane fitted to that frame's depth (IRLS, bottom 40 % of rows),
so pitch and roll stop accumulating; yaw and the relative translations stay the chain's. Only
the written poses change: the networks, the updates and their loss are those of the file before
it, so `--set adapt.ground_attitude=off` on this file runs the model shipped before it. TUM-layout
(indoor, hand-held) sequences run with the filter off.

Measured on the 12 driving sequences (jaxvo/pretrained/README.md, "The road's attitude"): meta
online mean t_err / r_err 5.50 / 2.77 against 5.80 / 3.49 without the filter; the gain was chosen
on these same sequences (0.01-0.05 give the same means within 0.1).

Run:
    jaxvo adapt --seq 09 --data ~/.cache/jaxvo/synth/town_fog-seed0-64x192-n600-r1 \\
        --ckpt pretrained:mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online-town_sunny.npz --online meta
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_online.py"),
                          "mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online",
                          ["adapt.ground_attitude=kitti"])
