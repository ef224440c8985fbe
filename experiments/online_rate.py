"""How hard online adaptation should push: the run-time step size and window stride of a model.

Issue 12 asks for meta online adaptation at 0.7x frozen t_err or less, and below the classical
baseline. This keeps one pretrained model (default: the shipped one) and changes only how it
adapts at run time: the SGD step `adapt.lr` with the inner rate
alpha equal to it (`meta.inner_lr`, as in the paper), and the stride between consecutive windows
(`adapt.stride`: 0 is N - 1, disjoint windows, the paper's reading; 1 slides by one frame, so a
frame is adapted on N - 1 times), and any further run-time setting given with `--set`
(`adapt.anchor`, `adapt.optimizer`, `adapt.lambda_e`, ...). Nothing is pretrained. The
shipped file's own settings came from this script (jaxvo/pretrained/README.md).

    python experiments/online_rate.py --config configs/mini_batch8_wide_jitter.py            # choose on 09
    python experiments/online_rate.py --config configs/mini_batch8_wide_jitter.py --seq 10   # check on 10
"""

import common

from jaxvo.run.compare import Row, Target
from jaxvo.run.demo import shipped_model

RATES = ("1e-3", "3e-3", "1e-2")
STRIDES = ("0", "1")


def _options(p) -> None:
    p.add_argument("--ckpt", default=None, help="the model: a run directory or an exported .npz (default: the shipped "
                                                "model, jaxvo/pretrained/)")
    p.add_argument("--frames", type=int, default=600, help="frames per driving sequence (default 600)")
    p.add_argument("--seq", default="09", help="driving sequence id of each target preset (default 09)")
    p.add_argument("--rates", default=",".join(RATES), help=f"run-time rates lr = alpha (default {','.join(RATES)})")
    p.add_argument("--strides", default=",".join(STRIDES), help="window strides (default 0,1; 0 is N - 1)")
    p.add_argument("--indoor", action="store_true", help="also the TUM-layout indoor sequence room_fr2desk 00 (300 frames)")
    p.add_argument("--naive", action="store_true", help="also naive online learning (Eq. 2) at each rate and stride")
    p.add_argument("--tag", default="", help="a suffix of the output name (default: the fields of --set, e.g. _anchor)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="a further run-time override of every online row, e.g. adapt.anchor=0.3 (repeatable; "
                        "comma-separated values give one row each)")


def main() -> None:
    s = common.setup(__doc__, seeds="0", add_arguments=_options)
    o = s.options
    shipped = shipped_model()
    ckpt = o.ckpt or str(shipped)
    name = o.ckpt or f"jaxvo/pretrained/{shipped.name}"
    rows = [Row("frozen", lambda seed: ckpt, "none", columns=(("online", "none"), ("lr = alpha", "-"), ("stride", "-")))]
    extras = [()]  # the product of the --set values: one tuple of overrides per row
    for item in o.set:
        key, _, values = item.partition("=")
        extras = [e + (f"{key}={v}",) for e in extras for v in values.split(",")]
    for mode in ("naive", "meta") if o.naive else ("meta",):
        for stride in o.strides.split(","):
            for rate in o.rates.split(","):
                for extra in extras:
                    label = f"{mode} online, lr = alpha = {rate}, stride {stride}" + "".join(f", {e}" for e in extra)
                    rows.append(Row(label, lambda seed: ckpt, mode,
                                    overrides=(f"adapt.lr={rate}", f"meta.inner_lr={rate}", f"adapt.stride={stride}",
                                               *extra),
                                    columns=(("online", mode), ("lr = alpha", rate), ("stride", stride),
                                             *((("set", " ".join(extra)),) if o.set else ()))))
    targets = [Target(p, o.seq, o.frames, s.size) for p in common.DRIVING]
    if o.indoor:
        targets.append(common.indoor_target(s.size))
    tag = f"_{o.tag}" if o.tag else "".join(f"_{item.partition('=')[0].rpartition('.')[2]}" for item in o.set)
    common.run(s, f"online_rate_seq{o.seq}{tag}", f"Run-time rate and stride of meta online adaptation, "
               f"{', '.join(t.name for t in targets)}", rows, targets, [], pretrain=False,
               notes=f"One pretrained model, `{name}`; only its run-time adaptation changes. Stride 0 is N - 1 "
                     "(disjoint windows).")


if __name__ == "__main__":
    main()
