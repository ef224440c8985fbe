"""The `mini_batch8_wide_jitter_fullres_ft_refine3_warp_online` config: the shipped model whose
refined poses are fed back into its meta online adaptation (`adapt.refine_warp = True`,
`adapt.refine_prior_on = "d_i"`; issue 12).

With `configs/mini_batch8_wide_jitter_fullres_ft_refine3_online.py` the three-level direct
refinement changed only the poses written; the adaptation's view synthesis kept warping with
the network's own pose, whose small rotations come out shrunk, and the depth learnt to make up
for them. Here the inner step of Eq. 3 (on D_i, the previous window, whose pairs have all been
refined by then) warps with the refined poses, as constants, so that theta' adapts its depth
and mask under them; the outer loss on D_{i+1}, whose gradient is the update, and the poses
read from it stay the network's own. Fed back into every window that contains a refined pair
(`refine_prior_on = "all"`), the depth and the network's lateral translation drift together
and the 09s got worse (jaxvo/pretrained/README.md). The naive rule has no D_i: it runs as
without feedback. The weights are the shipped model's.

Run:
    python experiments/online_rate.py --config configs/mini_batch8_wide_jitter_fullres_ft_refine3_warp_online.py \\
        --strides 1 --rates 0.05 --seq 09 --tag warp
"""

from pathlib import Path

from jaxvo import config


def get_config() -> config.Config:
    return config.variant(Path(__file__).with_name("mini_batch8_wide_jitter_fullres_ft_refine3_online.py"),
                          "mini_batch8_wide_jitter_fullres_ft_refine3_warp_online", ["adapt.refine_warp=True", "adapt.refine_prior_on=d_i"])
