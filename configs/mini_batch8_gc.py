"""The `mini_batch8_gc` config: `configs/mini_batch8.py` with SC-SfMLearner's geometry-consistency
term at its paper's weight, `loss.lambda_gc=0.5` (issue 12: does tying the pairs' depths through
the predicted pose give the translation a consistent scale?).

Run:
    python experiments/vo_quality.py --config configs/mini_batch8_gc.py --seeds 0
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8.py"), "mini_batch8_gc",
                          ["loss.lambda_gc=0.5"])
