"""The `mini64_batch8_wide_jitter_online` config: the shipped recipe
(`configs/mini_batch8_wide_jitter_online.py`: the `mini` network with the wide PoseNet, batch 8,
no weight decay, photometric jitter 0.4, the loss alone, 2,000 steps; run-time stride 1 and
lr = alpha = 0.1) at 64x208 instead of 32x96 (issue 12).

At 32x96 one pixel is about a degree of rotation, and the classical baseline at 128x416 is
still better than the shipped model on 11 of 12 driving sequences. The 64x208 `cpu` network
(`configs/cpu_vo_batch8_jitter.py`: 5 encoder levels, 3.6 M parameters) pretrains at under
0.5 steps/s here and adapts at about 1 fps; this keeps the shipped network, its three encoder
levels and its 480 k parameters, and only doubles the resolution, so that its turns are twice
as many pixels wide at about 4x the compute.

Measured (seed 0, 2026-12-21; `experiments/results/mini64_batch8_wide_jitter_online/`): not
better. Pretrained in 68.8 min at low priority beside two other jobs (0.5 steps/s); validation
on town_sunny 11 at steps 500-2,000 t_err 10.1, 11.4, 10.6, 9.0 %, r_err 15.6, 19.5, 28.0,
17.9, depth abs rel 0.29, 0.36, 0.31, 0.30. On the 09s frozen 74.12, 76.25, 69.37 % t_err (it did
not learn the turns, like seed 1 of the 32x96 recipe); meta online fog 30.22 / 28.51, dusk
13.86 / 14.75, photo 14.72 / 14.11 (the 64x208 baseline 16.43 / 26.45, 15.34 / 16.45, 7.47 /
9.77; the shipped 32x96 model 12.74 / 14.79, 10.35 / 10.50, 11.53 / 10.81), with the best depth
of any adapted model (abs rel 0.26-0.35). Meta online ran at 0.7-0.9 fps beside other jobs.
The 10s were not run.

Run:
    python experiments/vo_quality.py --config configs/mini64_batch8_wide_jitter_online.py --seeds 0 --no-indoor
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_online.py"),
                          "mini64_batch8_wide_jitter_online", ["model.height=64", "model.width=208"])
