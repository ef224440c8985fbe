"""The `cpu_vo` config: the `cpu` network (64x208, N = 3, 5-level encoders, 8-128 channels) with
a schedule for a model that does odometry on a 2-core CPU (issue 12's search).

Differences from `cpu`: outer, inner and run-time rates 5e-4 (equal, as in the paper), halved
every 3,000 steps, 9,000 steps, first-order meta-gradient, decoupled weight decay (coupled L2
through Adam kills layers whose own gradient is small: docs/fidelity.md), smoothness weight 1e-3
(0.5 flattens the depth: docs/fidelity.md). The fidelity readings
are the defaults (disjoint windows, per-window alignment and ConvLSTM state, run-time SGD).

Run:
    jaxvo pretrain --config configs/cpu_vo.py --out runs/cpu_vo   # town_sunny 00-08, 500 frames each
"""

import dataclasses

from jaxvo import config


def get_config() -> config.Config:
    c = config.cpu()
    return dataclasses.replace(
        c, name="cpu_vo",
        loss=dataclasses.replace(c.loss, lambda_r=1e-3),
        meta=dataclasses.replace(c.meta, first_order=True, inner_lr=5e-4),
        train=dataclasses.replace(c.train, lr=5e-4, lr_halve_every=3000, steps=9000, checkpoint_every=250,
                                  weight_decay_mode="decoupled"),
        adapt=dataclasses.replace(c.adapt, lr=5e-4),
        data=dataclasses.replace(c.data, source_frames=0),  # the preset's 500 frames a sequence
    )
