"""The fidelity grid (docs/fidelity.md): run-time optimiser x window overlap, for naive and meta
online learning, and the pretraining readings (sliding windows, decoupled weight decay).

Rows adapt the meta-pretrained model (`meta`, the faithful defaults) on unseen town_sunny 09 and
10 with each combination of `adapt.optimizer` (sgd: Eq. 2 / Eq. 3's plain step; adam) and
`adapt.stride` (0: disjoint pairs, N - 1 apart; 1: sliding windows), and add the models
pretrained with sliding windows (`meta_sliding`) and decoupled weight decay (`meta_decoupled`).

    python experiments/fidelity_grid.py --seeds 0,1,2
"""

import common

from jaxvo.run.compare import Row

GRID = [(opt, stride) for opt in ("sgd", "adam") for stride in ("disjoint", "sliding")]
STRIDE = {"disjoint": "adapt.stride=0", "sliding": "adapt.stride=1"}
# Adam's step at the paper's 1e-4 (the pre-fidelity setting); SGD at the model's own rate.
LR = {"sgd": (), "adam": ("adapt.lr=1e-4",)}


def _options(p) -> None:
    p.add_argument("--runtime-only", action="store_true",
                   help="only the run-time grid on the `meta` model (no meta_sliding / meta_decoupled pretraining)")


def main() -> None:
    s = common.setup(__doc__, add_arguments=_options)
    c = lambda online, opt, windows, pre: (("online", online), ("optimizer", opt), ("windows", windows), ("pretrain", pre))
    rows = [Row("meta, frozen", s.ckpt("meta"), "none", columns=c("-", "-", "disjoint", "meta"))]
    for online in ("naive", "meta"):
        for opt, stride in GRID:
            rows.append(Row(f"{online}, {opt}, {stride}", s.ckpt("meta"), online,
                            overrides=(f"adapt.optimizer={opt}", STRIDE[stride]) + LR[opt],
                            columns=c(online, opt, stride, "meta")))
    pretraining_rows = [
        Row("meta_sliding, frozen", s.ckpt("meta_sliding"), "none", columns=c("-", "-", "sliding", "sliding")),
        Row("meta_sliding + meta", s.ckpt("meta_sliding"), "meta", columns=c("meta", "sgd", "disjoint", "sliding")),
        Row("meta_decoupled, frozen", s.ckpt("meta_decoupled"), "none", columns=c("-", "-", "disjoint", "AdamW")),
        Row("meta_decoupled + meta", s.ckpt("meta_decoupled"), "meta", columns=c("meta", "sgd", "disjoint", "AdamW")),
    ]
    models = ["meta"]
    if not s.options.runtime_only:
        rows += pretraining_rows
        models += ["meta_sliding", "meta_decoupled"]
    targets = s.kitti_targets("town_sunny")
    rows += s.classical_rows(targets, None)
    name = "fidelity_grid_runtime" if s.options.runtime_only else "fidelity_grid"
    common.run(s, name, "Fidelity grid (miniature): town_sunny -> unseen 09, 10", rows, targets, models,
               notes="All models use the faithful defaults of docs/fidelity.md except the named difference.")


if __name__ == "__main__":
    main()
