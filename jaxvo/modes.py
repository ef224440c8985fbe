"""The names of the online-adaptation rules, the pretraining objectives, the run-time optimisers
and the rematerialisation policies.

One JAX-free place that the CLI (`--online` choices, `--help` stays fast), the config checks,
the jitted steps (`jaxvo.meta.online`) and the tables (`jaxvo.run.demo`) all read.
"""

ONLINE_MODES = ("none", "naive", "meta")  # frozen; Eq. 2; Eq. 3
# train.objective: one word per loss, shared with the online rules. "naive" is the loss alone,
# L(theta, D) (the paper's "standard" pretraining and its "naive" online learning, Eq. 2);
# "meta" is Eq. 3 in both. Records written before the one name said "standard"
# (`jaxvo.config.RENAMED_VALUES`).
OBJECTIVES = ("meta", "naive")
OPTIMIZERS = ("sgd", "adam")  # adapt.optimizer: Eq. 2 / Eq. 3's plain step, or Adam at adapt.lr
# adapt.gate: the meta rule's check that the inner step generalised (jaxvo.meta.online): off;
# skip the update; skip it and take the poses from theta's forward as well.
GATES = ("off", "update", "pose")
REMAT = ("none", "encoders")  # model.remat: what the backward recomputes (jaxvo/nets/remat.py)


def meta_gradient(first_order: bool | None) -> str | None:
    """The printed name of the meta-gradient that `meta.first_order` / `--first-order` / `--exact`
    choose (`None` for the rules that take no meta-gradient)."""
    return None if first_order is None else ("first-order" if first_order else "exact")


def add_meta_gradient_flags(parser, what: str) -> None:
    """`--first-order` / `--exact` into `args.first_order` (True / False; None: the model's
    `meta.first_order`), the one name of the choice from the config down to the metrics."""
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--first-order", dest="first_order", action="store_const", const=True, default=None,
                   help=f"{what} with the first-order meta-gradient (default: the model's meta.first_order)")
    g.add_argument("--exact", dest="first_order", action="store_const", const=False,
                   help=f"{what} with the exact meta-gradient (through the inner gradient)")
