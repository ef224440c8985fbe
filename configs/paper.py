"""The `paper` config: The paper's settings (section 5.1): 128x416, N = 9, full-width networks. A GPU job.

Run:
    jaxvo pretrain --config configs/paper.py --out runs/paper
"""

from jaxvo import config


def get_config() -> config.Config:
    return config.paper()
