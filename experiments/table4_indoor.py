"""Table 4 in miniature (KITTI -> TUM): the town_sunny model adapts on handheld indoor sequences
(room_handheld 00, 01, TUM layout, 30 Hz); TUM RPE translational RMSE in m/s (delta = 1 s).

    python experiments/table4_indoor.py --seeds 0,1,2
"""

import common

from jaxvo.run.compare import Row, Target
from jaxvo.data.synth import presets

FRAMES = 300  # 10 s at 30 Hz
RENDER = (96, 128)  # mini: rendered at 4:3, resized to the model's 32x96 by the loader (paper: 240x320)


def main() -> None:
    s = common.setup(__doc__)
    rows = [Row(f"town_sunny -> {label}", s.ckpt("meta"), mode, columns=(("online", mode),))
            for label, mode in (("frozen", "none"), ("naive online", "naive"), ("meta online", "meta"))]
    render = RENDER if s.config == "mini" else (240, 320)
    targets = [Target("room_handheld", q, FRAMES, render) for q in ("00", "01")]
    rows += s.classical_rows(targets, presets.get("room_handheld").size)
    common.run(s, "table4_indoor", "Table 4 (miniature): town_sunny 00-08 -> room_handheld 00, 01 (TUM)", rows,
               targets, ["meta"],
               notes="Indoor frames are rendered at 96x128 (4:3) and resized to the model's 32x96, as "
                     "the real TUM 640x480 frames would be; K is scaled with them.")


if __name__ == "__main__":
    main()
