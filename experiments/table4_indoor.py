"""Table 4 in miniature (KITTI -> TUM): the town_sunny model adapts on handheld indoor sequences
(room_handheld 00, 01, TUM layout, 30 Hz); TUM RPE translational RMSE in m/s (delta = 1 s).

    python experiments/table4_indoor.py --seeds 0,1,2
"""

import common

from jaxvo.compare import Row, Target

FRAMES = 300  # 10 s at 30 Hz
RENDER = (96, 128)  # rendered at 4:3, resized to the model's 32x96 by the loader


def main() -> None:
    args = common.parser(__doc__).parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = [Row(f"town_sunny -> {label}", common.ckpt("meta"), mode, columns=(("online", mode),))
            for label, mode in (("frozen", "none"), ("naive online", "naive"), ("meta online", "meta"))]
    targets = [Target("room_handheld", s, FRAMES, RENDER) for s in ("00", "01")]
    common.run("table4_indoor", "Table 4 (miniature): town_sunny 00-08 -> room_handheld 00, 01 (TUM)", rows,
               targets, ["meta"], seeds, progress=not args.no_progress,
               notes="Indoor frames are rendered at 96x128 (4:3) and resized to the model's 32x96, as "
                     "the real TUM 640x480 frames would be; K is scaled with them.")


if __name__ == "__main__":
    main()
