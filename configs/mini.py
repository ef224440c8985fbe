"""The miniature-experiment config: the `tiny` network (32x96, N = 3) with a short schedule.

Used by `jaxvo demo` and `experiments/`. Differences from the paper's settings, all for a
2-core CPU: 32x96 input instead of 128x416, N = 3 instead of 9, 3-level encoders with 4-16
channels, 2 loss scales, batch 2, 2,000 steps at lr 1e-3 (halved every 1,000) instead of
20,000 at 1e-4 (the inner rate alpha and the run-time step follow the outer rate: 1e-3), and
the first-order meta-gradient in pretraining, and the smoothness weight lambda_r = 1e-3
(monodepth2's) instead of 0.5, which on mean-normalised disparity flattens the depth to a
constant. The fidelity settings take the paper's readings (docs/fidelity.md).

Run:
    jaxvo pretrain --config configs/mini.py --out runs/mini
"""

from jaxvo.config import mini


def get_config():
    return mini()
