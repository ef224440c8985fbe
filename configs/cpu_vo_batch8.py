"""The `cpu_vo_batch8` config: `configs/cpu_vo.py`'s network (64x208, N = 3, 5-level encoders,
8-128 channels) with the recipe that first taught the 32x96 PoseNet yaw (`configs/mini_batch8.py`):
batch 8, no weight decay, the loss alone (issue 12).

At 64x208 the classical baseline is 2-3x better than at 32x96 on the issue's targets (fog r_err
26 against 37 deg/100 m), so this asks whether the learned model gains as much from the pixels.
Differences from `cpu_vo`: batch 8 (was 2), `train.weight_decay=0`, `train.objective=naive`,
2,000 steps with the rate halved every 1,000.

Run:
    python experiments/vo_quality.py --config configs/cpu_vo_batch8.py --seeds 0
"""

import dataclasses

from jaxvo import config


def get_config() -> config.Config:
    c = config.cpu()
    return dataclasses.replace(
        c, name="cpu_vo_batch8",
        loss=dataclasses.replace(c.loss, lambda_r=1e-3),
        meta=dataclasses.replace(c.meta, first_order=True, inner_lr=5e-4),
        train=dataclasses.replace(c.train, batch_size=8, weight_decay=0.0, objective="naive", lr=5e-4,
                                  lr_halve_every=1000, steps=2000, checkpoint_every=250),
        adapt=dataclasses.replace(c.adapt, lr=5e-4),
        data=dataclasses.replace(c.data, source_frames=0),  # the preset's 500 frames a sequence
    )
