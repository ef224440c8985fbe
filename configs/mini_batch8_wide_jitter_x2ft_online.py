"""The `mini_batch8_wide_jitter_x2ft_online` config: the shipped model fine-tuned at twice its
resolution, 64x192 (issue 12).

Pretrained from scratch at 64x208 the shipped recipe did not learn the turns in 2,000 steps
(`configs/mini64_batch8_wide_jitter_online.py`: frozen 69-76 % on the 09s). The shipped 32x96
model has learnt them, and its weights do not depend on the resolution (the convolutions, and
the pose head after its global average), so this config starts from it (`train.init`, a warm
start: the shipped parameters and `F_s`, fresh Adam moments) and trains 1,000 more steps on the
source domain rendered at 64x192, where one pixel is half a degree of rotation: a coarse-to-fine
schedule. The rate is half the shipped recipe's, 5e-4, halved at step 500. The run-time step is
half the shipped one, `adapt.lr = meta.inner_lr = 0.05`, as at twice the resolution a pose moves
each pixel twice as far (the loss at 64x192 around the 32x96 networks wanted it so:
`configs/mini_batch8_wide_jitter_fullres_lr05_online.py`).

Run (`train.init` names the shipped file as `pretrained:NAME`, found in the installed package):
    jaxvo pretrain --config configs/mini_batch8_wide_jitter_x2ft_online.py \\
        --out experiments/runs/mini_batch8_wide_jitter_x2ft_online/meta-s0
    python experiments/online_rate.py --config configs/mini_batch8_wide_jitter_x2ft_online.py --strides 1 \\
        --rates 0.05 --ckpt experiments/runs/mini_batch8_wide_jitter_x2ft_online/meta-s0 --seq 09
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    # The fine-tune of `mini_batch8_wide_jitter_fullres_ft_online.py` (same base, schedule and
    # run-time step), with the networks at the windows' 64x192 instead of pooled to 32x96.
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_ft_online.py"),
                          "mini_batch8_wide_jitter_x2ft_online", ["model.input_downsample=1"])
