"""The `mini_batch8_wide_camera` config: `configs/mini_batch8_wide_jitter.py` with a wider jitter
(0.5: factors in [0.5, 1.5]) and the target cameras' post effects (issue 12): white balance
(channel gains in [0.8, 1.2]), a per-frame exposure drift (log std 0.02, twice dusk's) and pixel
noise (sigma up to 4/255).

The jitter model beats the classical baseline's r_err at 32x96 on fog and photo but stays at 3x
its t_err on dusk, whose camera is the one that differs most from the source's: exposure 0.6
with a warm tint (1.15, 0.95, 0.8), an exposure that drifts within a window, and 3/255 noise.
None of those was in pretraining; this asks whether they are what dusk lacks.

Run:
    python experiments/vo_quality.py --config configs/mini_batch8_wide_camera.py --seeds 0
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide.py"), "mini_batch8_wide_camera",
                          ["train.aug_jitter=0.5", "train.aug_colour=0.2", "train.aug_drift=0.02",
                           "train.aug_noise=0.016"])
