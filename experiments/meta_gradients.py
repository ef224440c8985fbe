"""Exact vs first-order meta-gradients, side by side: pretraining and online adaptation each way,
accuracy after adaptation on town_sunny 09, 10 and fps.

    python experiments/meta_gradients.py --seeds 0
"""

import common

from jaxvo.compare import Row


def main() -> None:
    args = common.parser(__doc__, seeds="0").parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = []
    for pre, model in (("first-order", "meta"), ("exact", "meta_exact")):
        for run_grad, fo in (("first-order", True), ("exact", False)):
            rows.append(Row(f"pretrain {pre}, online {run_grad}", common.ckpt(model), "meta", first_order=fo,
                            columns=(("pretrain", pre), ("online", run_grad))))
    common.run("meta_gradients", "Exact vs first-order meta-gradients (miniature): town_sunny -> unseen 09, 10",
               rows, common.kitti_targets("town_sunny"), ["meta", "meta_exact"], seeds,
               progress=not args.no_progress)


if __name__ == "__main__":
    main()
