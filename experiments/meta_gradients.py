"""Exact vs first-order meta-gradients, side by side: pretraining and online adaptation each way,
accuracy after adaptation on town_sunny 09, 10 and fps.

    python experiments/meta_gradients.py --seeds 0
    python experiments/meta_gradients.py --seeds 0 --pretrained first-order   # skip exact pretraining
"""

import common

from jaxvo.run.compare import Row

PRETRAINED = {"first-order": "meta", "exact": "meta_exact"}


def main() -> None:
    s = common.setup(__doc__, seeds="0", add_arguments=lambda p: p.add_argument(
        "--pretrained", choices=("both", *PRETRAINED), default="both",
        help="which pretrainings to include (default both; exact pretraining costs the most)"))
    which = s.options.pretrained
    pres = list(PRETRAINED) if which == "both" else [which]
    rows = []
    for pre in pres:
        for run_grad, fo in (("first-order", True), ("exact", False)):
            rows.append(Row(f"pretrain {pre}, online {run_grad}", s.ckpt(PRETRAINED[pre]), "meta", first_order=fo,
                            columns=(("pretrain", pre), ("online", run_grad))))
    common.run(s, "meta_gradients", "Exact vs first-order meta-gradients (miniature): town_sunny -> unseen 09, 10",
               rows, s.kitti_targets("town_sunny"), [PRETRAINED[p] for p in pres])


if __name__ == "__main__":
    main()
