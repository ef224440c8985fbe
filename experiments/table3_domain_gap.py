"""Table 3 in miniature ("Carla -> KITTI"): pretrain on the flat virtual domain, adapt on the
photographic town (town_photo 09, 10: textures, vignetting, noise, other intrinsics and camera height).

    python experiments/table3_domain_gap.py --seeds 0,1,2
"""

import common

from jaxvo.run.compare import Row
from jaxvo.data.synth import presets


def main() -> None:
    s = common.setup(__doc__)
    rows = [Row(f"virtual_flat -> {label}", s.ckpt("meta_virtual"), mode, columns=(("online", mode),))
            for label, mode in (("frozen", "none"), ("naive online", "naive"), ("meta online", "meta"))]
    targets = s.kitti_targets("town_photo")
    rows += s.classical_rows(targets, presets.get("town_photo").size)
    common.run(s, "table3_domain_gap", "Table 3 (miniature): virtual_flat 00-08 -> town_photo 09, 10", rows,
               targets, ["meta_virtual"])


if __name__ == "__main__":
    main()
