"""Section 5.5 in miniature: the window length N (3 and 5), accuracy and fps, frozen and meta online.

    python experiments/window_length.py --seeds 0
"""

import common

from jaxvo.run.compare import Row


def main() -> None:
    s = common.setup(__doc__, seeds="0")
    rows = []
    for n, model in ((3, "meta"), (5, "meta_n5")):
        for label, mode in (("frozen", "none"), ("meta online", "meta")):
            rows.append(Row(f"N = {n}, {label}", s.ckpt(model), mode, columns=(("N", str(n)), ("online", mode))))
    common.run(s, "window_length", "Window length N (miniature): town_sunny -> unseen 09, 10", rows,
               s.kitti_targets("town_sunny"), ["meta", "meta_n5"])


if __name__ == "__main__":
    main()
