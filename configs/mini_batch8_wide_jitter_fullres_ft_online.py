"""The `mini_batch8_wide_jitter_fullres_ft_online` config: the shipped 32x96 networks fine-tuned
with the loss at 64x192 (`model.input_downsample = 2`; issue 12).

At run time only, this loss on the shipped weights at half the step was the strongest
candidate of the fifth session (`configs/mini_batch8_wide_jitter_fullres_lr05_online.py`: mean
13.36 % / 10.30 over the 12 driving sequences, at most 0.7x frozen on 11 of 12). Pretrained
with it from scratch, the recipe did not learn the turns
(`configs/mini_batch8_wide_jitter_fullres_online.py`). This config starts from the shipped
weights instead (`train.init`, fresh Adam moments) and trains them 1,000 more steps with that
loss on the source domain rendered at 64x192, at half the recipe's rate (5e-4, halved at step
500), so that pretraining and the online updates see the same loss. Run-time step as the
candidate: `adapt.lr = meta.inner_lr = 0.05`.

Run (`train.init` names the shipped file as `pretrained:NAME`, found in the installed package):
    jaxvo pretrain --config configs/mini_batch8_wide_jitter_fullres_ft_online.py \\
        --out experiments/runs/mini_batch8_wide_jitter_fullres_ft_online/meta-s0
    python experiments/online_rate.py --config configs/mini_batch8_wide_jitter_fullres_ft_online.py --strides 1 \\
        --rates 0.05 --ckpt experiments/runs/mini_batch8_wide_jitter_fullres_ft_online/meta-s0 --seq 09
"""

from pathlib import Path

from jaxvo import config

BASE = "pretrained:mini_batch8_wide_jitter_online-town_sunny.npz"  # the 32x96 model shipped until 2026-12-22


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_online.py"),
                          "mini_batch8_wide_jitter_fullres_ft_online",
                          [f"train.init={BASE}", "train.steps=1000", "train.lr=0.0005", "train.lr_halve_every=500",
                           "train.val_every=250", "train.checkpoint_every=250", "adapt.lr=0.05", "meta.inner_lr=0.05"])
