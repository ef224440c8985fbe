"""jaxvo.poses.associate (the one stamp association: TUM loader and ATE) against TUM's associate.py.

`_tum_associate` is a transcription of `associate()` of the TUM RGB-D tools' associate.py:
every candidate `(a, b)` with `|a - (b + offset)| < max_difference`, sorted as the tuples
`(difference, a, b)`, taken greedily without reusing either stamp, the matches sorted. Stamps
are multiples of 1/64 s so that differences are exact and ties (broken by stamp value) occur.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxvo.poses.associate import associate


def _tum_associate(first_stamps, second_stamps, offset, max_difference):
    first_keys, second_keys = list(first_stamps), list(second_stamps)
    potential_matches = [(abs(a - (b + offset)), a, b)
                         for a in first_keys for b in second_keys
                         if abs(a - (b + offset)) < max_difference]
    potential_matches.sort()
    matches = []
    for diff, a, b in potential_matches:
        if a in first_keys and b in second_keys:
            first_keys.remove(a)
            second_keys.remove(b)
            matches.append((a, b))
    matches.sort()
    return matches


stamps = st.lists(st.integers(0, 160), unique=True, max_size=40).map(lambda xs: [x / 64 for x in xs])
case = st.tuples(stamps, stamps, st.sampled_from([0.0, 1 / 64, -3 / 64, 0.01]),
                 st.sampled_from([1 / 64, 2 / 64, 3 / 64, 0.02, 0.05]))


@settings(max_examples=150, deadline=None)
@given(case, st.randoms(use_true_random=False))
def test_associate_is_tum_associate(c, rnd):
    a, b, offset, max_dt = c
    rnd.shuffle(a)
    rnd.shuffle(b)  # any order
    pairs = associate(np.array(a), np.array(b), max_dt=max_dt, offset=offset)
    assert sorted((a[i], b[j]) for i, j in pairs) == _tum_associate(a, b, offset, max_dt)
    assert list(pairs[:, 0]) == sorted(pairs[:, 0])


def test_associate_is_greedy_one_to_one_within_threshold():
    gt = np.array([0.00, 0.010, 0.030, 1.00])
    est = np.array([0.004, 0.012, 0.5, 1.0199, 1.02])
    ia, ib = associate(gt, est, max_dt=0.02).T
    # 0.010-0.012 (diff .002) first, then 0.00-0.004; 0.030 is free but 0.012 is taken;
    # 1.0199 is within 0.02 of 1.00, 1.02 is not (strict).
    assert list(zip(ia, ib)) == [(0, 0), (1, 1), (3, 3)]


def test_associate_threshold_is_strict():
    # 0.25 and 0.5 are exact in binary: a difference equal to the threshold is rejected.
    ia, _ = associate(np.array([0.5, 2.0]), np.array([0.75, 2.125]), max_dt=0.25).T
    assert list(ia) == [1]
