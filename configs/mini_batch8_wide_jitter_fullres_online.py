"""The `mini_batch8_wide_jitter_fullres_online` config: the shipped recipe
(`configs/mini_batch8_wide_jitter_online.py`) with its loss at twice the networks' resolution
(issue 12).

The windows are 64x192; the networks see them area-averaged to 32x96 (`model.input_downsample
= 2`: the shipped network, its cost and its receptive field unchanged), and their disparities
and masks are upsampled back to 64x192 for the warping and the loss, as in monodepth2's
full-resolution loss. At 32x96 one pixel is about a degree of rotation; at 64x192 the same
turn moves the loss's pixels twice as far, in pretraining and in the online updates.

Run:
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter_fullres_online.py --seeds 0 --no-indoor
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_online.py"),
                          "mini_batch8_wide_jitter_fullres_online",
                          ["model.height=64", "model.width=192", "model.input_downsample=2"])
