"""The `mini_batch8_wide_jitter` config: `configs/mini_batch8_wide.py` with photometric jitter,
`train.aug_jitter=0.4` (brightness, contrast and saturation of half the windows scaled by
factors in [0.6, 1.4]; issue 12).

On the unseen town_sunny 09 (the source's own look) the frozen `mini_batch8_wide` model is
already near the classical baseline at 32x96 (t_err 25.7 %, r_err 23.0 deg/100 m against
18.2 / 25.4) and reads turns at their size (yaw gain 1.2, correlation +0.89), but on the
target looks (fog, dusk, photo) it falls to r_err 30-56. Jitter spans the targets' exposure
(dusk: 0.6) and contrast; this asks whether an appearance-robust PoseNet keeps its turns there.

Run:
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter.py --seeds 0
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide.py"), "mini_batch8_wide_jitter",
                          ["train.aug_jitter=0.4"])
