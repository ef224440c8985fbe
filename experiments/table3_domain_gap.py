"""Table 3 in miniature ("Carla -> KITTI"): pretrain on the flat virtual domain, adapt on the
photographic town (town_photo 09, 10: textures, vignetting, noise, other intrinsics and camera height).

    python experiments/table3_domain_gap.py --seeds 0,1,2
"""

import common

from jaxvo.compare import Row


def main() -> None:
    args = common.parser(__doc__).parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = [Row(f"virtual_flat -> {label}", common.ckpt("meta_virtual"), mode, columns=(("online", mode),))
            for label, mode in (("frozen", "none"), ("naive online", "naive"), ("meta online", "meta"))]
    common.run("table3_domain_gap", "Table 3 (miniature): virtual_flat 00-08 -> town_photo 09, 10", rows,
               common.kitti_targets("town_photo"), ["meta_virtual"], seeds, progress=not args.no_progress)


if __name__ == "__main__":
    main()
