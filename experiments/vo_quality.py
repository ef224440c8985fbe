"""Issue 12's table: the learned VO against the classical baseline on unseen target domains.

Three driving sequences from three target presets (town_fog, town_dusk, town_photo; sequence
09, never in pretraining: the source is town_sunny 00-08) and one TUM-layout indoor sequence
(room_fr2desk 00), each with the classical baseline at the model's size and at the preset's
native size, and the learned model frozen, with naive online learning and with meta online
learning.

    python experiments/vo_quality.py --config configs/cpu_vo.py --seeds 0 --frames 600
    python experiments/vo_quality.py --config configs/cpu_vo.py --seeds 0 --no-pretrain   # the latest checkpoint as it is
    python experiments/vo_quality.py --config configs/mini_batch8_wide.py --seeds 0 --presets town_sunny --no-indoor
        # the source's own look on its unseen sequence 09 (not the issue's test; vo_quality_town_sunny.*)
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter.py --seeds 0 --seq 10 --no-indoor
        # the same targets' sequence 10, held out from every choice made on 09 (vo_quality_seq10.*)
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter_online.py --seeds 0 --seq 12 \
        --ckpt jaxvo/pretrained/mini_batch8_wide_jitter_online-town_sunny.npz   # the base model, as shipped until 2026-12-22
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online.py --seeds 0 --seq 12 \
        --ckpt jaxvo/pretrained/mini_batch8_wide_jitter_fullres_ft_refine3_far_quad_vehicle_anchor_ground_online-town_sunny.npz --no-indoor   # the shipped model
"""

import common

from jaxvo.data.synth import presets
from jaxvo.run.compare import Row, Target

DRIVING = common.DRIVING


def _options(p) -> None:
    p.add_argument("--frames", type=int, default=600, help="frames per driving sequence (default 600)")
    p.add_argument("--seq", default="09", help="driving sequence id of each target preset (default 09; others write "
                                              "vo_quality[_<presets>]_seq<id>.*)")
    p.add_argument("--presets", default=",".join(DRIVING),
                   help=f"driving presets (default {','.join(DRIVING)}; others write vo_quality_<presets>.*)")
    p.add_argument("--no-indoor", action="store_true", help="leave out the TUM-layout indoor sequence")
    p.add_argument("--ckpt", default=None, help="adapt this model (a run directory or an exported .npz, with its own "
                                                "config) instead of pretraining the config's; implies --no-pretrain")
    p.add_argument("--no-pretrain", action="store_true",
                   help="adapt from the checkpoints on disk as they are (a run still training: its latest step)")


def main() -> None:
    s = common.setup(__doc__, seeds="0", add_arguments=_options)
    o = s.options
    ckpt = (lambda seed: o.ckpt) if o.ckpt else s.ckpt("meta")
    rows = [Row(label, ckpt, mode, columns=(("online", mode),))
            for label, mode in (("learned, frozen", "none"), ("learned, naive online", "naive"),
                                ("learned, meta online", "meta"))]
    driving = o.presets.split(",")
    for name in driving:
        presets.get(name)  # an unknown preset is an error naming the presets
    targets = [Target(p, o.seq, o.frames, s.size) for p in driving]
    rows += s.classical_rows(targets, presets.get(driving[0]).size)
    if not o.no_indoor:
        targets.append(common.indoor_target(s.size))
    name = ("vo_quality" if driving == list(DRIVING) else "vo_quality_" + "_".join(driving)) + (
        "" if o.seq == "09" else f"_seq{o.seq}")
    common.run(s, name, f"Issue 12: learned VO vs classical, town_sunny 00-08 -> {', '.join(t.name for t in targets)}",
               rows, targets, [] if o.ckpt else ["meta"], pretrain=not (o.no_pretrain or o.ckpt),
               notes="Segment lengths per sequence are in the protocol line (a quarter and a half of each "
                     "path, as the driving sequences are shorter than the devkit's 100 m - 800 m). The classical "
                     "rows process each sequence at the size their label names."
                     + (f" The learned rows adapt `{o.ckpt}` with its own config (no pretraining here)." if o.ckpt
                        else ""))


if __name__ == "__main__":
    main()
