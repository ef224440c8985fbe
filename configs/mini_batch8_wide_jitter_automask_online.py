"""The `mini_batch8_wide_jitter_automask_online` config: the shipped recipe
(`configs/mini_batch8_wide_jitter_online.py`) with monodepth2's auto-masking in the loss,
`loss.automask=True`, in pretraining and at run time (issue 12).

Auto-masking drops from the appearance term every pixel whose error against the *unwarped*
previous frame is already below its error against the warped one: a static camera, objects
moving with it, and regions without texture, where no pose changes the error. Fog is the look
on which online adaptation of the shipped model spends its step on a loss that barely moves
(fog 10: meta online 21.90 % t_err against 15.12 % frozen); its distant half is such a region.
MaskNet stays (the paper's), so the mask and the auto-mask multiply. The run-time rule is the
shipped one (stride 1, lr = alpha = 0.1).

Measured (seed 0, 2026-12-21; `experiments/results/mini_batch8_wide_jitter_automask_online/`):
**the translation collapses.** Pretrained in 11.9 min beside two other jobs; validation on
town_sunny 11 at steps 500-2,000: t_err 103.0, 98.8, 98.0, 98.7 %, depth abs rel 0.93 -> 0.66
(the shipped run: 9.1 % and 0.38 at step 2,000). On its own training sequence
(`experiments/pose_diagnostics.py --ckpt RUN --preset town_sunny --seq 00 --frames 200`) it
reads the rotation (pitch correlation +0.88, yaw +0.50) but not the translation: predicted tz
std 0.0008 against the truth's 0.138 m. Frozen on the 09s t_err 90.8, 94.1, 89.9 % (fog, dusk,
photo); the evaluation was stopped after the naive rows (83.6-94.1 %; `vo_quality_stopped.log`).
With the true depth and pose, warping beats the unwarped frame on 81 % of the in-view pixels
at 32x96 (96 % at 128x416, town_sunny 00; `python experiments/automask_probe.py`), so the
mask does not starve the loss at the truth. The likely mechanism (a reading, not measured):
near a motion that is too small, a pixel whose forward flow the pose under-estimates is
explained better by the unwarped frame and leaves the loss, with the evidence that the motion
is larger. At run time only, on the shipped weights
(`online_rate_seq09_automask.md` in the shipped config's results), it is worse too: fog 09
19.64 / 25.47, dusk 20.70 / 20.63, photo 12.67 / 11.34 (shipped 12.74 / 14.79, 10.35 / 10.50,
11.53 / 10.81). Not shipped.

Run:
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter_automask_online.py --seeds 0 --no-indoor
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_online.py"),
                          "mini_batch8_wide_jitter_automask_online", ["loss.automask=True"])
