"""Tables 1 and 5 in miniature: pretrain on town_sunny 00-08, adapt online on unseen 09-10.

Rows: the meta-pretrained model frozen, with naive online learning and with online
meta-learning; the ablations of Table 5 (meta without ConvLSTM, without feature alignment,
without both) and the standard-pretrained backbone frozen and with naive online learning.

    python experiments/table1_outdoor.py --seeds 0,1,2
"""

import common

from jaxvo.run.compare import Row
from jaxvo.data.synth import presets

FA_OFF = ("meta.feature_align=False",)


def main() -> None:
    s = common.setup(__doc__)
    c = lambda online, pre, lstm, fa: (("online", online), ("pretrain", pre), ("LSTM", lstm), ("FA", fa))
    rows = [
        Row("standard, frozen", s.ckpt("standard"), "none", columns=c("-", "standard", "yes", "yes")),
        Row("standard + naive", s.ckpt("standard"), "naive", columns=c("naive", "standard", "yes", "yes")),
        Row("meta, frozen", s.ckpt("meta"), "none", columns=c("-", "meta", "yes", "yes")),
        Row("meta + naive", s.ckpt("meta"), "naive", columns=c("naive", "meta", "yes", "yes")),
        Row("meta, no LSTM, no FA", s.ckpt("meta_nolstm"), "meta", overrides=FA_OFF, columns=c("meta", "meta", "-", "-")),
        Row("meta, no FA", s.ckpt("meta"), "meta", overrides=FA_OFF, columns=c("meta", "meta", "yes", "-")),
        Row("meta, no LSTM", s.ckpt("meta_nolstm"), "meta", columns=c("meta", "meta", "-", "yes")),
        Row("meta (ours)", s.ckpt("meta"), "meta", columns=c("meta", "meta", "yes", "yes")),
    ]
    targets = s.kitti_targets("town_sunny")
    rows += s.classical_rows(targets, presets.get("town_sunny").size)
    common.run(s, "table1_outdoor", "Tables 1 and 5 (miniature): town_sunny 00-08 -> unseen 09, 10", rows,
               targets, ["meta", "standard", "meta_nolstm"])


if __name__ == "__main__":
    main()
