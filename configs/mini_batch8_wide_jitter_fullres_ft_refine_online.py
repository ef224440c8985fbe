"""The `mini_batch8_wide_jitter_fullres_ft_refine_online` config: the shipped model with each
output pose refined by direct photometric alignment (`adapt.refine_levels = 1`; issue 12).

The network's rotations are shrunk and biased: after meta online adaptation on town_fog 09 its
per-frame pitch has a gain of 0.63 against the truth and a bias of +0.067 deg per frame, which
alone is most of the sequence's r_err (removing the mean pitch error takes r_err from 11.07 to
3.82 deg/100 m). Gauss-Newton on the warp's photometric residuals, from the network's pose
with its depth held fixed (jaxvo/geometry/refine.py), takes each pair's rotation, vertical and
forward translation and an affine brightness change to the photometric optimum at the loss's
64x192. The lateral translation stays the network's: with the network's depth refining it too
traded yaw against it (fog 09 10.56 % / 8.26 against 6.49 / 4.08 with it fixed). The weights,
the losses and the updates are the shipped model's; only the written poses change.

Run:
    python experiments/online_rate.py --config configs/mini_batch8_wide_jitter_fullres_ft_refine_online.py \\
        --strides 1 --rates 0.05 --ckpt experiments/runs/mini_batch8_wide_jitter_fullres_ft_online/meta-s0 --seq 09
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_ft_online.py"),
                          "mini_batch8_wide_jitter_fullres_ft_refine_online", ["adapt.refine_levels=1"])
