"""The `mini_batch8_wide_jitter_fullres_online` config: the shipped recipe
(`configs/mini_batch8_wide_jitter_online.py`) with its loss at twice the networks' resolution
(issue 12).

The windows are 64x192; the networks see them area-averaged to 32x96 (`model.input_downsample
= 2`: the shipped network, its cost and its receptive field unchanged), and their disparities
and masks are upsampled back to 64x192 for the warping and the loss, as in monodepth2's
full-resolution loss. At 32x96 one pixel is about a degree of rotation; at 64x192 the same
turn moves the loss's pixels twice as far, in pretraining and in the online updates.

Measured (seed 0, 2026-12-22; jaxvo/pretrained/README.md, "The loss at twice the networks'
resolution"; `experiments/results/mini_batch8_wide_jitter_fullres_online/`):
- pretrained with it: 61.0 min beside other jobs; validation on town_sunny 11 at step 2,000
  t_err 11.31 %, r_err 26.90, depth abs rel 0.261 (the shipped run: 9.1, 10.4, 0.377). It did
  not learn the turns: frozen on the 09s 65.37, 91.01, 70.76 %, meta online fog 09 26.47 %.
  Not better.
- the shipped weights with this loss at run time only (`--set` the three model fields): the
  best rows yet on fog 09, fog 10 and photo 09 (9.44, 9.53, 7.04 %), and worse on all four
  dusk sequences. The mean t_err over the 12 driving sequences is 16.50 %, against the shipped
  rule's 13.17. Not shipped. At half the step (`--rates 0.05`) the mean is 13.36 % / 10.30
  against 13.17 / 10.37, better on every fog and (in t_err) worse on every dusk sequence, and at most 0.7x
  frozen on 11 of 12 (shipped 9). It is the strongest candidate so far; not yet shipped.

Run:
    python experiments/vo_quality.py --config configs/mini_batch8_wide_jitter_fullres_online.py --seeds 0 --no-indoor
    python experiments/online_rate.py --config configs/mini_batch8_wide_jitter_fullres_online.py --strides 1 \
        --rates 0.1 --set model.height=64 --set model.width=192 --set model.input_downsample=2 \
        --tag fullres_runtime --seq 09     # the shipped weights, the loss at 64x192 at run time
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_online.py"),
                          "mini_batch8_wide_jitter_fullres_online",
                          ["model.height=64", "model.width=192", "model.input_downsample=2"])
