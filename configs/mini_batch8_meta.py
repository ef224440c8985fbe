"""The `mini_batch8_meta` config: `configs/mini_batch8.py` (the `mini` network at batch 8,
without weight decay) pretrained with the online meta-objective (Eq. 3, first-order, as `mini`)
instead of the loss alone (issue 12's probes).

Run:
    jaxvo pretrain --config configs/mini_batch8_meta.py --out runs/mini_batch8_meta
    python experiments/vo_quality.py --config configs/mini_batch8_meta.py --seeds 0
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8.py"), "mini_batch8_meta",
                          ["train.objective=meta"])
