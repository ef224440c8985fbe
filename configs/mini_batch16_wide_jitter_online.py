"""The `mini_batch16_wide_jitter_online` config: the shipped recipe (`configs/mini_batch8_wide_jitter_online.py`)
at batch 16 instead of 8 (issue 12).

A batch of 8 instead of 2 was what taught the PoseNet yaw (README, "Why the PoseNet does not
learn yaw"); the unrolled ConvLSTM (`model.lstm_unroll`, on in the CPU presets) makes a
pretraining step about twice as fast, so batch 16 costs the wall time batch 8 did. This asks
whether twice the windows per step, at the same 2,000 steps and schedule, make a better model.
The run-time rule is the shipped one (stride 1, lr = alpha = 0.1).

Measured (seed 0, 2026-12-21; `experiments/results/mini_batch16_wide_jitter_online/vo_quality.md`):
not better. Pretrained in 23.7 min beside the test suite (1.97 steps/s alone); validation on
town_sunny 11 at step 2,000 t_err 9.80 %, r_err 19.88, abs rel 0.317 (the shipped run: 9.1,
10.4, 0.377). On the 09s, meta online fog 19.80 / 16.55, dusk 22.85 / 22.57, photo 8.16 / 10.17
(t_err % / r_err), against the shipped file's 12.74 / 14.79, 10.35 / 10.50, 11.53 / 10.81:
better on photo only, and above the 32x96 baseline on dusk. Seed 2 on the 10s, paired with the
batch-8 seed 2 (`experiments/results/mini_batch16_wide_jitter_online/vo_quality_seq10.md`): meta online fog 34.50 / 26.86, dusk 42.70 / 27.59,
photo 12.07 / 9.50, against 24.92 / 19.91, 18.27 / 16.23, 11.96 / 9.25. Not shipped.

Run:
    python experiments/vo_quality.py --config configs/mini_batch16_wide_jitter_online.py --seeds 0 --no-indoor
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_online.py"), "mini_batch16_wide_jitter_online",
                          ["train.batch_size=16"])
