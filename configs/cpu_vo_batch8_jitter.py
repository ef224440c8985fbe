"""The `cpu_vo_batch8_jitter` config: `configs/cpu_vo_batch8.py` (64x208, N = 3, 5-level
encoders, batch 8, no weight decay, the loss alone, 2,000 steps) with the photometric jitter of
the shipped 32x96 model, `train.aug_jitter=0.4` (brightness, contrast and saturation of half the
windows scaled by factors in [0.6, 1.4]; issue 12).

`cpu_vo_batch8` beat the 64x208 classical baseline on fog 10 but lost its depth on dusk 10
(abs rel 1.20, t_err 104 %). At 32x96 the same jitter took dusk 10 from r_err 30 to 15 after
meta online; this asks whether it does so at 64x208. Its PoseNet, (8, 16, 32, 64, 128) with a
64-unit head, is already wider than the shipped model's.

Run:
    python experiments/vo_quality.py --config configs/cpu_vo_batch8_jitter.py --seeds 0 --seq 10 --no-indoor
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("cpu_vo_batch8.py"), "cpu_vo_batch8_jitter",
                          ["train.aug_jitter=0.4"])
