"""Tables 1 and 5 in miniature: pretrain on town_sunny 00-08, adapt online on unseen 09-10.

Rows: the meta-pretrained model frozen, with naive online learning and with online
meta-learning; the ablations of Table 5 (meta without ConvLSTM, without feature alignment,
without both) and the standard-pretrained backbone frozen and with naive online learning.

    python experiments/table1_outdoor.py --seeds 0,1,2
"""

import common

from jaxvo.compare import Row

FA_OFF = ("meta.feature_align=False",)


def main() -> None:
    args = common.parser(__doc__).parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    c = lambda online, pre, lstm, fa: (("online", online), ("pretrain", pre), ("LSTM", lstm), ("FA", fa))
    rows = [
        Row("standard, frozen", common.ckpt("standard"), "none", columns=c("-", "standard", "yes", "yes")),
        Row("standard + naive", common.ckpt("standard"), "naive", columns=c("naive", "standard", "yes", "yes")),
        Row("meta, frozen", common.ckpt("meta"), "none", columns=c("-", "meta", "yes", "yes")),
        Row("meta + naive", common.ckpt("meta"), "naive", columns=c("naive", "meta", "yes", "yes")),
        Row("meta, no LSTM, no FA", common.ckpt("meta_nolstm"), "meta", overrides=FA_OFF, columns=c("meta", "meta", "-", "-")),
        Row("meta, no FA", common.ckpt("meta"), "meta", overrides=FA_OFF, columns=c("meta", "meta", "yes", "-")),
        Row("meta, no LSTM", common.ckpt("meta_nolstm"), "meta", columns=c("meta", "meta", "-", "yes")),
        Row("meta (ours)", common.ckpt("meta"), "meta", columns=c("meta", "meta", "yes", "yes")),
    ]
    common.run("table1_outdoor", "Tables 1 and 5 (miniature): town_sunny 00-08 -> unseen 09, 10", rows,
               common.kitti_targets("town_sunny"), ["meta", "standard", "meta_nolstm"], seeds,
               progress=not args.no_progress)


if __name__ == "__main__":
    main()
