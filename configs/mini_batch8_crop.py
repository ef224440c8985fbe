"""The `mini_batch8_crop` config: `configs/mini_batch8.py` with SfMLearner's random scale-crop
(`train.aug_crop=0.15`: windows enlarged up to 1.15x and cropped back, intrinsics with them) and
horizontal flips (`train.aug_flip=0.5`), issue 12's augmentation probe: do more camera models and
mirrored turns give a PoseNet that generalises better to the unseen target domains?

Run:
    python experiments/vo_quality.py --config configs/mini_batch8_crop.py --seeds 0
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8.py"), "mini_batch8_crop",
                          ["train.aug_crop=0.15", "train.aug_flip=0.5"])
