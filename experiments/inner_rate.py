"""Why meta and naive online adaptation agree here: the inner rate alpha of Eq. 3 at run time.

At the paper's alpha = 1e-4 the inner step `theta - alpha grad L(theta, D_i)` barely moves the
weights, so the meta update is the naive one taken on the next window. This probe keeps the
meta-pretrained model (pretrained at alpha = 1e-4) and raises alpha at run time only.

    python experiments/inner_rate.py --seeds 0,1
"""

import common

from jaxvo.run.compare import Row

ALPHAS = ("1e-4", "1e-3", "1e-2", "1e-1", "1")


def main() -> None:
    s = common.setup(__doc__, seeds="0,1")
    rows = [Row("meta + naive", s.ckpt("meta"), "naive", columns=(("online", "naive"), ("alpha", "-")))]
    rows += [Row(f"meta online, alpha = {a}", s.ckpt("meta"), "meta", overrides=(f"meta.inner_lr={a}",),
                 columns=(("online", "meta"), ("alpha", a))) for a in ALPHAS]
    common.run(s, "inner_rate", "Run-time inner rate alpha (miniature): town_sunny -> unseen 09, 10", rows,
               s.kitti_targets("town_sunny"), ["meta"],
               notes="The model was pretrained at alpha = 1e-4 (first-order); only the run-time alpha changes.")


if __name__ == "__main__":
    main()
