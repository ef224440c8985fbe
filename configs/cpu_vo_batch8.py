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

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    # The decay mode is moot at zero decay; "coupled" keeps the config equal to the recorded run's.
    return config.variant(Path(__file__).with_name("cpu_vo.py"), "cpu_vo_batch8",
                          ["train.batch_size=8", "train.weight_decay=0.0", "train.weight_decay_mode=coupled",
                           "train.objective=naive", "train.lr_halve_every=1000", "train.steps=2000"])
