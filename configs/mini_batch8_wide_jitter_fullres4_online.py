"""The `mini_batch8_wide_jitter_fullres4_online` config: the shipped recipe with its loss at four
times the networks' resolution (128x384 windows, `model.input_downsample = 4`: the networks
still see 32x96) (issue 12).

Measured at run time only, on the shipped weights (2026-12-22,
`experiments/results/mini_batch8_wide_jitter_fullres_online/online_rate_seq09_fullres4_runtime_stopped.log`):
meta online on town_fog 09 reached t_err 46.61 % / r_err 38.47 deg/100 m at 0.7 fps, against
12.74 / 14.79 at the network's own 32x96 and 9.44 / 10.82 with the loss at 64x192
(`configs/mini_batch8_wide_jitter_fullres_online.py`); the run was stopped there. Not pretrained.

Run:
    python experiments/online_rate.py --config configs/mini_batch8_wide_jitter_fullres4_online.py --strides 1 \\
        --rates 0.1 --set model.height=128 --set model.width=384 --set model.input_downsample=4 \\
        --tag fullres4_runtime --seq 09
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_online.py"),
                          "mini_batch8_wide_jitter_fullres4_online",
                          ["model.height=128", "model.width=384", "model.input_downsample=4"])
