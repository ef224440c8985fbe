"""The `mini_batch8_wide_jitter_meta` config: the shipped recipe, `configs/mini_batch8_wide_jitter.py`,
pretrained with the online meta-objective (Eq. 3, first-order, as `mini`) instead of the loss
alone (issue 12).

The shipped recipe's seeds differ by 2x in t_err on the targets (seed 0 reads fog 09's turn at
60 % of its size, seed 1 at 18 %), and online adaptation helps it on some targets (dusk 10:
0.41x frozen) and hurts on others (the demo's fog 09). With the `mini` PoseNet at batch 8 the
meta-objective helped (`configs/mini_batch8_meta.py`: t_err 40.4 % against 47.1 % after meta
online on the unseen town_sunny 09). This asks whether it makes the wide PoseNet's adaptation,
and its seeds, dependable. A step costs 2-3x the naive one.

Run:
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter_meta.py --seeds 0
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter.py"), "mini_batch8_wide_jitter_meta",
                          ["train.objective=meta"])
