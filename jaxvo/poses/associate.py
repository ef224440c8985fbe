"""Stamp association as TUM RGB-D's `associate.py` and `evaluate_ate.py`: greedy, best-first, one-to-one.

The one association of jaxvo: the TUM loader pairs depth maps with images by it, and the ATE
of `jaxvo.eval` pairs estimated with true poses by it.

All pairs `(a_i, b_j)` with `|a_i - (b_j + offset)| < max_dt` are sorted by that difference
and accepted smallest first, each stamp used at most once.
"""

from __future__ import annotations

import numpy as np


def associate(a: np.ndarray, b: np.ndarray, *, max_dt: float = 0.02, offset: float = 0.0) -> np.ndarray:
    """Matches two stamp lists.

    Args:
        a: `(N,)` stamps (s), any order.
        b: `(M,)` stamps (s), any order.
        max_dt: largest accepted difference (s), exclusive as in associate.py.
        offset: added to `b` before comparing.

    Returns:
        `(P, 2)` int64 index pairs `(i, j)`, sorted by `i`.
    """
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64) + offset
    if len(a) == 0 or len(b) == 0:
        return np.zeros((0, 2), np.int64)
    order = np.argsort(b, kind="stable")
    bs = b[order]
    lo = np.searchsorted(bs, a - max_dt, side="left")
    hi = np.searchsorted(bs, a + max_dt, side="right")
    cand_i = np.repeat(np.arange(len(a)), hi - lo)
    cand_k = np.concatenate([np.arange(l, h) for l, h in zip(lo, hi)]) if len(cand_i) else np.zeros(0, np.int64)
    diff = np.abs(a[cand_i] - bs[cand_k])
    keep = diff < max_dt
    cand_i, cand_k, diff = cand_i[keep], cand_k[keep], diff[keep]
    used_a, used_b, pairs = np.zeros(len(a), bool), np.zeros(len(b), bool), []
    # Ties as associate.py's sort of (difference, a, b): by stamp value, not by input position.
    for n in np.lexsort((cand_k, a[cand_i], diff)):
        i, j = cand_i[n], order[cand_k[n]]
        if not used_a[i] and not used_b[j]:
            used_a[i] = used_b[j] = True
            pairs.append((i, j))
    pairs.sort()
    return np.array(pairs, np.int64).reshape(-1, 2)
