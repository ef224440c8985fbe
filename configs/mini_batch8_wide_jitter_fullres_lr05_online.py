"""The `mini_batch8_wide_jitter_fullres_lr05_online` config: a run-time config for the shipped
weights, not a pretraining recipe. The loss is at 64x192 around the 32x96 networks
(`configs/mini_batch8_wide_jitter_fullres_online.py`), at half the shipped run-time step,
`adapt.lr = meta.inner_lr = 0.05` (issue 12).

At twice the resolution a pose moves each pixel twice as far, so the loss's gradient is about
twice as large. That makes half the step the match of the shipped 0.1 at 32x96; the reasoning
is not measured. The model file is the shipped one rebased (`jaxvo.model_io.rebase`, which keeps
`pretrained_size` 32x96 in the record):

    python experiments/rebase_model.py jaxvo/pretrained/mini_batch8_wide_jitter_online-town_sunny.npz \\
        configs/mini_batch8_wide_jitter_fullres_lr05_online.py experiments/runs/fullres_lr05.npz
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter_fullres_lr05_online.py --seeds 0 \\
        --no-indoor --ckpt experiments/runs/fullres_lr05.npz

Measured (2026-12-22; jaxvo/pretrained/README.md, "The loss at twice the networks'
resolution"): meta online on the 12 driving sequences has a mean of 13.36 % / 10.30 deg/100 m,
against the shipped rule's 13.17 / 10.37, and is at most 0.7x frozen on 11 of 12. On the 09s,
the 64x192 classical baseline is better on dusk and photo
(`experiments/results/mini_batch8_wide_jitter_fullres_lr05_online/vo_quality.md`). Not shipped.
Pretraining with this config would not pretrain the shipped weights: they were pretrained at 32x96.
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_online.py"),
                          "mini_batch8_wide_jitter_fullres_lr05_online", ["adapt.lr=0.05", "meta.inner_lr=0.05"])
