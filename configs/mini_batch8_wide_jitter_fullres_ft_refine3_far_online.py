"""The `mini_batch8_wide_jitter_fullres_ft_refine3_far_online` config: the shipped model's
refinement from early in the eleventh session until its depth tilt
(`configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_tilt_online.py`). Its three-level pose
refinement (`configs/mini_batch8_wide_jitter_fullres_ft_refine3_online.py`)
weighs each pixel's photometric residuals by the depth it holds, `(1 + c) d / (d + c median d)`
with c = 3 (`adapt.refine_far_weight = 3`; jaxvo/meta/online.py `far_weight`; issue 12, tenth
and eleventh sessions), so that the near pixels, whose flow the depth's errors move most, count
less.

On the 12 unseen driving sequences (600 frames at 64x192, meta online at lr = alpha = 0.05,
stride 1) the mean t_err / r_err went from 9.29 / 6.40 (unweighted) to 9.06 / 6.09: t_err better
on 8 of 12, r_err on 9 (jaxvo/pretrained/README.md). The weights, the losses and the updates are
the unweighted file's; only the written poses change.

Run:
    jaxvo adapt --seq 09 --data ~/.cache/jaxvo/synth/town_fog-seed0-64x192-n600-r1 \\
        --ckpt pretrained:mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online-town_sunny.npz --online meta \\
        --set adapt.ground_attitude=off --set adapt.depth_scale_anchor=0.0 \\
        --set adapt.refine_tilt=False --set adapt.refine_lateral_zero=off
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_ft_refine3_online.py"),
                          "mini_batch8_wide_jitter_fullres_ft_refine3_far_online",
                          ["adapt.refine_far_weight=3.0"])
