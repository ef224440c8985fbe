"""The `mini_batch8_wide` config: `configs/mini_batch8.py` with a PoseNet of 4x the channels,
(16, 32, 64) and a 64-unit head, instead of the `tiny` network's (4, 8, 16) and 16 (issue 12).

With labels (experiments/pose_supervised.py, batch 8, 1,000 steps, unseen town_sunny 09) this
PoseNet learns yaw to +0.82 correlation, against +0.68 for the `mini` PoseNet; this config asks
whether the self-supervised loss then teaches it too.

Run:
    python experiments/vo_quality.py --config configs/mini_batch8_wide.py --seeds 0
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8.py"), "mini_batch8_wide",
                          ["model.pose_channels=(16, 32, 64)", "model.pose_hidden=64"])
