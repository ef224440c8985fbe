"""The `mini_batch8_wide_jitter_fullres_ft_refine3_online` config: the fine-tuned model with each
output pose refined by direct photometric alignment coarse to fine over three pyramid levels
(`adapt.refine_levels = 3`: 16x48, 32x96, 64x192; issue 12). Shipped from the eighth session to
the tenth; since the twelfth the shipped model is its variant with the near pixels weighted down,
a quadratic log-depth correction estimated and the vehicle's motion model,
`configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_online.py`.

At one level (`configs/mini_batch8_wide_jitter_fullres_ft_refine_online.py`) the refinement
fixed the pitch and roll but left most of the yaw error on the turning sequences: on town_dusk
10 the yaw gain went only from 0.53 to 0.60 (-0.13 deg per frame of bias) and the sequence
stayed at 23.95 % / 17.63. A turn of one degree is about two pixels at 64x192, beyond the reach
of a bilinear gradient at the finest level; the coarse levels bring it within reach (dusk 10 at
three levels: yaw gain 0.92, 7.07 % / 5.80, offline on the same run's depths). The weights, the
losses and the updates are the shipped model's; only the written poses change.

Run:
    python experiments/online_rate.py --config configs/mini_batch8_wide_jitter_fullres_ft_refine3_online.py \\
        --strides 1 --rates 0.05 --seq 09 --tag refine3
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_ft_online.py"),
                          "mini_batch8_wide_jitter_fullres_ft_refine3_online", ["adapt.refine_levels=3"])
