"""The `tiny` config: The smallest end-to-end config (32x96, N = 3): smoke tests, seconds per compile.

Run:
    jaxvo pretrain --config configs/tiny.py --out runs/tiny
"""

from jaxvo import config


def get_config() -> config.Config:
    return config.tiny()
