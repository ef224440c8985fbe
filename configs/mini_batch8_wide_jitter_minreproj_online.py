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
MaskNet. The run-time rule is the shipped one (stride 1,
lr = alpha = 0.1).

Run:
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter_minreproj_online.py --seeds 0 --no-indoor
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_online.py"),
                          "mini_batch8_wide_jitter_minreproj_online",
                          ["loss.min_reprojection=True", "loss.use_mask=False"])
