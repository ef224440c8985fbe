"""The self-supervised loss `L = lambda_a L_a + lambda_r L_r` over scales (section 4.4)."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxvo.config import LossConfig
from jaxvo.losses.photometric import appearance_loss
from jaxvo.losses.reprojection import auto_mask, min_reprojection_loss
from jaxvo.losses.smoothness import edge_aware_smoothness


class ScaleTerms(NamedTuple):
    """Everything one scale contributes, all `(B', H_s, W_s, C)` with `B' = B (N - 1)` pairs.

    With `loss.min_reprojection` the targets are all N frames (`B' = B N`) and `warped`,
    `valid` and `source` carry a candidate axis, `(B', 2, H_s, W_s, C)`: the target rebuilt
    from its previous and its next frame (a missing neighbour has `valid = 0`).
    """

    target: jax.Array  # I_t, 3 channels
    warped: jax.Array  # I_hat_t: I_{t-1} warped into view t, 3 channels
    valid: jax.Array  # 1 where I_hat_t is defined
    mask: jax.Array | None  # MaskNet output, or None without MaskNet
    disp: jax.Array  # disparity of I_t
    source: jax.Array | None = None  # I_{t-1} unwarped (auto-masking's identity reconstruction)


def self_supervised_loss(scales: list[ScaleTerms], cfg: LossConfig) -> tuple[jax.Array, dict]:
    """Multi-scale loss, SfMLearner-style: each disparity scale warps its own image pyramid level.

    `L = mean_s [lambda_a L_a(s) + lambda_r L_r(s) / 2^s]`; the smoothness weight halves per
    scale as in SfMLearner, and the mean over scales keeps the magnitude independent of their
    number. Departures from the paper's text, kept from SfMLearner/monodepth2 and documented in
    docs/fidelity.md: `L_r` is on mean-normalised disparity (not depth) and has the `1 / 2^s`
    scale weight. The peers' switches `loss.min_reprojection` and `loss.automask`
    (monodepth2) replace the appearance term's pixels as losses/reprojection.py describes.

    Returns:
        Scalar loss and a dict of its scale-averaged terms (`appearance`, `smoothness`).
    """
    app, smooth = [], []
    pe_kw = dict(alpha_s=cfg.alpha_s, window=cfg.ssim_window, l1=cfg.l1)
    for s, t in enumerate(scales):
        if cfg.min_reprojection:  # monodepth2 (losses/reprojection.py); no MaskNet (config check)
            app.append(min_reprojection_loss(t.target, t.warped, t.valid, t.source if cfg.automask else None,
                                             **pe_kw))
        else:
            valid = t.valid * auto_mask(t.target, t.warped, t.source, **pe_kw) if cfg.automask else t.valid
            app.append(appearance_loss(t.target, t.warped, valid, t.mask if cfg.use_mask else None,
                                       lambda_m=cfg.lambda_m, **pe_kw))
        smooth.append(edge_aware_smoothness(t.disp, t.target) / 2.0**s)
    app, smooth = jnp.mean(jnp.stack(app)), jnp.mean(jnp.stack(smooth))
    return cfg.lambda_a * app + cfg.lambda_r * smooth, {"appearance": app, "smoothness": smooth}
