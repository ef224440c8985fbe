"""Section 5.5 in miniature: the window length N (3 and 5), accuracy and fps, frozen and meta online.

    python experiments/window_length.py --seeds 0
"""

import common

from jaxvo.compare import Row


def main() -> None:
    args = common.parser(__doc__, seeds="0").parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = []
    for n, model in ((3, "meta"), (5, "meta_n5")):
        for label, mode in (("frozen", "none"), ("meta online", "meta")):
            rows.append(Row(f"N = {n}, {label}", common.ckpt(model), mode, columns=(("N", str(n)), ("online", mode))))
    common.run("window_length", "Window length N (miniature): town_sunny -> unseen 09, 10", rows,
               common.kitti_targets("town_sunny"), ["meta", "meta_n5"], seeds, progress=not args.no_progress)


if __name__ == "__main__":
    main()
