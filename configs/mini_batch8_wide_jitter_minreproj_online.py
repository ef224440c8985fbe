"""The `mini_batch8_wide_jitter_minreproj_online` config: the shipped recipe
(`configs/mini_batch8_wide_jitter_online.py`) with monodepth2's per-pixel minimum reprojection in
place of MaskNet's explainability mask, in pretraining and at run time (issue 12):
`loss.min_reprojection=True` (every frame of the window rebuilt from its previous and its next
frame, each pixel taking the smaller error, so a pixel occluded in one neighbour is explained
by the other) and `loss.use_mask=False` (the per-pixel minimum replaces the mask; the config
check requires it).

Without monodepth2's auto-masking: with `loss.automask=True` as well, the same recipe's
translation collapsed (validation on town_sunny 11 t_err 106.6 % and 105.3 % at steps 500 and
1,000; the run was stopped), as `configs/mini_batch8_wide_jitter_automask_online.py` did with
MaskNet. The run-time rule is the shipped one (stride 1, lr = alpha = 0.1).

Measured (seed 0, 2026-12-21; `experiments/results/mini_batch8_wide_jitter_minreproj_online/`):
pretrained in 16.0 min beside a 64x208 pretraining (2.2 steps/s); validation on town_sunny 11
at steps 500-2,000 t_err 9.2, 11.8, 9.8, 11.5 %, r_err 5.8, 15.6, 5.7, 9.9, depth abs rel
0.54, 0.49, 0.63, 0.56 (the shipped run at 2,000: 9.1, 10.4, 0.38). Meta online on the 12
driving sequences, against the shipped model: better on fog 10, dusk 10 and fog 12 in both
errors, worse on the other six held-out ones (fog 13 35.37 % t_err, above the 32x96 baseline's
33.10), mixed on the 09s; mean over the nine held-out sequences t_err 16.77 % / r_err 12.08
against the shipped 13.83 / 9.82; depth abs rel 0.36-0.82 against 0.30-0.39. Not shipped.

Run:
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter_minreproj_online.py --seeds 0 --no-indoor
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter_minreproj_online.py --seeds 0 --seq 10 --no-indoor
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_online.py"),
                          "mini_batch8_wide_jitter_minreproj_online",
                          ["loss.min_reprojection=True", "loss.use_mask=False"])
