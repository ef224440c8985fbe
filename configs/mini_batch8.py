"""The `mini_batch8` config: the `mini` network (32x96, N = 3) trained on 4x the windows per
step, without weight decay, on the loss alone (issue 12's probes).

The first self-supervised jaxvo model that estimates yaw: after 1,000 steps its yaw correlation
with the truth on the unseen town_sunny 09 is +0.57 (`mini`, batch 2 with the paper's coupled
decay: -0.10 after 2,000 steps). Differences from `mini`: batch 8 (was 2), `train.weight_decay=0`
(coupled L2 through Adam holds the PoseNet's outputs constant for the first thousand steps),
`train.objective=naive` (the meta-objective costs 2-3x a step; this is the cheap probe of the
recipe, not the shipped model).

Run:
    jaxvo pretrain --config configs/mini_batch8.py --out runs/mini_batch8
    python experiments/vo_quality.py --config configs/mini_batch8.py --seeds 0
"""

import dataclasses

from jaxvo import config


def get_config() -> config.Config:
    c = config.mini()
    return dataclasses.replace(
        c, name="mini_batch8",
        train=dataclasses.replace(c.train, batch_size=8, weight_decay=0.0, objective="naive"),
    )
