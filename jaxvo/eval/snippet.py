"""The legacy 5-frame snippet ATE of SfMLearner, for comparison with that family's numbers only.

It divides the RMSE by sqrt(5) again, as the original code does (docs/eval.md, "Protocols").
"""

from __future__ import annotations

import numpy as np

from jaxvo.eval.stats import check_pair
from jaxvo.poses.se3 import inverse


def snippet_ate(gt: np.ndarray, est: np.ndarray, snippet: int = 5) -> dict:
    """LEGACY 5-frame snippet ATE of SfMLearner (Zhou et al. 2017), for comparison only.

    For every run of `snippet` consecutive frames (stride 1), positions relative to the
    snippet's first frame, a per-snippet least-squares scale, and
    `ATE_k = sqrt(sum ||s p_i - g_i||^2) / snippet`: the original code divides by the frame
    count, not its square root, so this is RMSE / sqrt(snippet). The true per-snippet RMSE,
    `sqrt(sum / snippet)`, is reported beside it.

    Args:
      gt: `(T, 4, 4)` ground-truth poses.
      est: `(T, 4, 4)` estimated poses, index-associated (any scale).
      snippet: frames per snippet.

    Returns:
      dict with `ate5_legacy_mean`, `ate5_legacy_std` (m, SfMLearner's numbers),
      `ate5_rmse_mean` (m, the true RMSE) and `n_snippets`; NaN when `T < snippet`.
    """
    gt, est = check_pair(gt, est)
    n = len(gt) - snippet + 1
    if n < 1:
        nan = float("nan")
        return {"ate5_legacy_mean": nan, "ate5_legacy_std": nan, "ate5_rmse_mean": nan,
                "n_snippets": 0}
    idx = np.arange(n)[:, None] + np.arange(snippet)[None, :]

    def local(p):
        # Positions of frames k..k+snippet-1 in frame k: inv(P_k) @ P_{k+i}.
        return (inverse(p[idx[:, :1]]) @ p[idx])[..., :3, 3]

    g, p = local(gt), local(est)
    denom = np.sum(p * p, axis=(1, 2))
    s = np.where(denom > 0, np.sum(g * p, axis=(1, 2)) / np.where(denom > 0, denom, 1.0), 0.0)
    sq = np.sum((s[:, None, None] * p - g) ** 2, axis=(1, 2))
    legacy = np.sqrt(sq) / snippet
    return {
        "ate5_legacy_mean": float(np.mean(legacy)),
        "ate5_legacy_std": float(np.std(legacy)),
        "ate5_rmse_mean": float(np.mean(np.sqrt(sq / snippet))),
        "n_snippets": int(n),
    }
