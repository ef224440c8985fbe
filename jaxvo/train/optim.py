"""The pretraining optimizer (section 5.1): Adam with coupled L2 weight decay, halving rates.

The paper trains with PyTorch's `Adam(weight_decay=4e-4)`, whose decay is added to the gradient
before the moment estimates (coupled L2, not AdamW), so the chain is decay -> Adam -> rate.
Both the outer rate and the inner rate alpha of Eq. 3 are halved every `lr_halve_every` steps.
"""

from __future__ import annotations

import jax.numpy as jnp
import optax

from jaxvo.config import Config


def halving(base: float, every: int):
    """Schedule `step -> base * 0.5 ** (step // every)` (traceable)."""

    def schedule(step):
        return base * jnp.power(0.5, jnp.floor_divide(step, every)).astype(jnp.float32)

    return schedule


def pretrain_optimizer(cfg: Config) -> optax.GradientTransformation:
    """`add_decayed_weights(wd) -> scale_by_adam(b1, b2) -> scale_by_learning_rate(halving lr)`.

    With `train.weight_decay_mode="decoupled"` the decay moves after Adam (AdamW: `w -= lr (adam(g)
    + wd w)`). Coupled L2 through Adam shrinks a weight whose own gradient is small by up to
    `lr` per step whatever its size, which can drive a layer feeding LayerNorm below the norm's
    epsilon, after which it stays dead; decoupled decay shrinks it by `lr * wd` relative.
    """
    t = cfg.train
    if t.weight_decay_mode == "decoupled":
        return optax.chain(
            optax.scale_by_adam(b1=t.adam_b1, b2=t.adam_b2),
            optax.add_decayed_weights(t.weight_decay),
            optax.scale_by_learning_rate(halving(t.lr, t.lr_halve_every)),
        )
    return optax.chain(
        optax.add_decayed_weights(t.weight_decay),
        optax.scale_by_adam(b1=t.adam_b1, b2=t.adam_b2),
        optax.scale_by_learning_rate(halving(t.lr, t.lr_halve_every)),
    )


def outer_lr(cfg: Config, step):
    """The outer learning rate at `step`."""
    return halving(cfg.train.lr, cfg.train.lr_halve_every)(step)


def inner_lr(cfg: Config, step):
    """alpha of Eq. 3 at `step` (paper: 1e-4, halved with the outer rate)."""
    return halving(cfg.meta.inner_lr, cfg.train.lr_halve_every)(step)
