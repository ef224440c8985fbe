"""The pretraining state: everything that changes from step to step, as one NamedTuple.

`TrainState` is a plain pytree (parameters and optimizer state are nested dicts/NamedTuples of
arrays), so it is donated to the jitted step, sharded by `train.parallel`, and saved whole by
`train.checkpoint`. The network structure (`graphdef`) is static and never part of the state.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from jaxvo.config import Config
from jaxvo.nets import model
from jaxvo.train import optim


class TrainState(NamedTuple):
    """Pretraining state.

    Attributes:
        params: network parameters theta (plain nested dict).
        opt_state: optax state of `optim.pretrain_optimizer(cfg)`.
        source_stats: `{layer: FeatureStats(mean (), var ())}`, the collected source statistics
            `F_s` (section 4.3), an EMA of the statistics seen in training.
        step: `()` int32, number of steps taken (skipped non-finite steps included).
        key: `(2,)` uint32 PRNG key of the run; the step folds in `step` where it needs noise.
    """

    params: Any
    opt_state: Any
    source_stats: dict
    step: jax.Array
    key: jax.Array


def create(cfg: Config) -> tuple[Any, TrainState]:
    """A fresh state for `cfg`: weights from `cfg.train.seed`, zero optimizer moments.

    Returns:
        `(graphdef, state)`.
    """
    key = jax.random.PRNGKey(cfg.train.seed)
    init_key, run_key = jax.random.split(key)
    graphdef, params, stats = model.init(init_key, cfg.model)
    opt_state = optim.pretrain_optimizer(cfg).init(params)
    return graphdef, TrainState(params, opt_state, stats, jnp.zeros((), jnp.int32), run_key)


def abstract(cfg: Config) -> tuple[Any, TrainState]:
    """`(graphdef, TrainState of jax.ShapeDtypeStruct)` for `cfg`, without allocating weights."""
    graphdefs = []

    def build():
        graphdef, state = create(cfg)
        graphdefs.append(graphdef)  # static structure, free of tracers
        return state

    shapes = jax.eval_shape(build)
    return graphdefs[0], shapes


def warm_start(state: TrainState, path) -> TrainState:
    """`state` with the parameters and source statistics of the model at `path` (`train.init`).

    Args:
        state: a fresh state (`create`); its optimizer moments, step and key are kept.
        path: a model file (`.npz`), run directory or `pretrained:NAME.npz` (`jaxvo.model_io.load`).

    Raises:
        FileNotFoundError: `path` does not exist.
        ValueError: the model's parameters or statistics do not fit `state` (`model_io.refit`:
            names the first array that is missing, extra or of another shape).
    """
    from jaxvo import model_io

    if not model_io.resolve(path).exists():
        raise FileNotFoundError(f"train.init={path}: no such model file or run directory")
    params, stats = model_io.refit(model_io.load(path), (state.params, state.source_stats), f"train.init={path}")
    return state._replace(params=params, source_stats=stats)
