"""The names of the online-adaptation rules and of the run-time optimisers.

One JAX-free place that the CLI (`--online` choices, `--help` stays fast), the config checks,
the jitted steps (`jaxvo.meta.online`) and the tables (`jaxvo.run.demo`) all read.
"""

ONLINE_MODES = ("none", "naive", "meta")  # frozen; Eq. 2; Eq. 3
OPTIMIZERS = ("sgd", "adam")  # adapt.optimizer: Eq. 2 / Eq. 3's plain step, or Adam at adapt.lr
