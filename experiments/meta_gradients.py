"""Exact vs first-order meta-gradients, side by side: pretraining and online adaptation each way,
accuracy after adaptation on town_sunny 09, 10 and fps.

    python experiments/meta_gradients.py --seeds 0
"""

import common

from jaxvo.compare import Row


def main() -> None:
    s = common.setup(__doc__, seeds="0")
    rows = []
    for pre, model in (("first-order", "meta"), ("exact", "meta_exact")):
        for run_grad, fo in (("first-order", True), ("exact", False)):
            rows.append(Row(f"pretrain {pre}, online {run_grad}", s.ckpt(model), "meta", first_order=fo,
                            columns=(("pretrain", pre), ("online", run_grad))))
    common.run(s, "meta_gradients", "Exact vs first-order meta-gradients (miniature): town_sunny -> unseen 09, 10",
               rows, s.kitti_targets("town_sunny"), ["meta", "meta_exact"])


if __name__ == "__main__":
    main()
