"""The `mini_batch8_wide_jitter_fullres_ft_dusk_online` config: the shipped fine-tune
(`configs/mini_batch8_wide_jitter_fullres_ft_online.py`) with the camera effects of dusk in its
augmentation: a per-frame log-exposure drift of std 0.03 and pixel noise up to sigma 0.015
(about 4/255) on top of the jitter (issue 12).

The loss at 64x192 made the shipped weights better on fog and worse on dusk (exposure 0.6,
sigma 3/255, exposure drift), at run time alone and fine-tuned alike
(jaxvo/pretrained/README.md). This asks whether seeing dusk's noise and drift in pretraining
closes that gap. One seed, measured on the 10s and 13s, the dusk sequences where the fine-tune
lost most.

Measured (2026-12-22, meta online at 0.05, t_err % / r_err, the shipped fine-tune in brackets):
dusk 10 28.20 / 22.34 (25.20 / 18.85), dusk 13 20.02 / 12.72 (26.27 / 22.82), fog 13 31.95 /
24.94 (14.48 / 11.38); the other three within a point. No gain; not shipped.

    jaxvo pretrain --config configs/mini_batch8_wide_jitter_fullres_ft_dusk_online.py \\
        --out experiments/runs/mini_batch8_wide_jitter_fullres_ft_dusk_online/meta-s0
    python experiments/online_rate.py --config configs/mini_batch8_wide_jitter_fullres_ft_dusk_online.py \\
        --strides 1 --rates 0.05 --ckpt experiments/runs/mini_batch8_wide_jitter_fullres_ft_dusk_online/meta-s0 --seq 10
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_ft_online.py"),
                          "mini_batch8_wide_jitter_fullres_ft_dusk_online", ["train.aug_drift=0.03", "train.aug_noise=0.015"])
