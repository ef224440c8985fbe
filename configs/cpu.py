"""The `cpu` config: A CPU-sized model: 64x208, N = 3, quarter-width networks, 5 encoder levels.

Run:
    jaxvo pretrain --config configs/cpu.py --out runs/cpu
"""

from jaxvo import config


def get_config() -> config.Config:
    return config.cpu()
