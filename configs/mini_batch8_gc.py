"""The `mini_batch8_gc` config: `configs/mini_batch8.py` with SC-SfMLearner's geometry-consistency
term at its paper's weight, `loss.lambda_gc=0.5` (issue 12: does tying the pairs' depths through
the predicted pose give the translation a consistent scale?).

Run:
    python experiments/vo_quality.py --config configs/mini_batch8_gc.py --seeds 0
"""

import dataclasses

from jaxvo import config


def get_config() -> config.Config:
    c = config.mini()
    return dataclasses.replace(
        c, name="mini_batch8_gc",
        loss=dataclasses.replace(c.loss, lambda_gc=0.5),
        train=dataclasses.replace(c.train, batch_size=8, weight_decay=0.0, objective="naive"),
    )
