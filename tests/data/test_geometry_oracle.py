"""Geometry oracle: the renderer, the loaders and jaxvo.geometry agree on every convention.

Warping frame t into frame t+1 with frame t+1's exact depth and `T_src_tgt = inv(T_w_t) T_w_{t+1}`
through jaxvo's own `inverse_warp` must reproduce frame t+1 (up to sampling and occlusions).
This is the only test of tests/data that imports JAX.
"""

from __future__ import annotations

import numpy as np
import pytest

from jaxvo.data import open_sequence, synth
from jaxvo.geometry import warp  # first-party: a broken import must fail, not skip
from jaxvo.poses import se3


def _photometric_error(seq, t, scale=None):
    src = seq.load_image(t).astype(np.float32) / 255
    tgt = seq.load_image(t + 1).astype(np.float32) / 255
    depth = seq.load_depth(t + 1)
    T = se3.inverse(seq.gt_poses[t]) @ seq.gt_poses[t + 1]
    out, valid = warp.inverse_warp(src[None], depth[None, ..., None], T[None].astype(np.float32), seq.K[None].astype(np.float32))
    mask = (np.asarray(valid)[0, ..., 0] > 0) & (depth > 0)
    err = np.abs(np.asarray(out)[0] - tgt).mean(-1)[mask]
    # A wrong pose (identity) must be clearly worse: the oracle can tell right from wrong.
    bad, bvalid = warp.inverse_warp(src[None], depth[None, ..., None], np.eye(4, dtype=np.float32)[None], seq.K[None].astype(np.float32))
    bmask = (np.asarray(bvalid)[0, ..., 0] > 0) & (depth > 0)
    return np.median(err), mask.mean(), np.median(np.abs(np.asarray(bad)[0] - tgt).mean(-1)[bmask])


@pytest.fixture(scope="module")
def kitti_seq(tmp_path_factory):
    root = tmp_path_factory.mktemp("oracle")
    synth.write_sequence("town_sunny", root, "00", frames=6, size=(64, 208), seed=5, workers=1)
    return open_sequence("00", data_root=root)


def test_warp_with_exact_depth_and_pose_reproduces_next_kitti_frame(kitti_seq):
    for t in (0, 3):
        err, coverage, wrong = _photometric_error(kitti_seq, t)
        assert coverage > 0.5
        assert err < 0.02, f"median photometric error {err:.4f} at frame {t}"
        assert wrong > 2 * err


def test_warp_with_exact_depth_and_pose_reproduces_next_tum_frame(tum_dir):
    # TUM depth frames are 0-15 ms off their colour frames and GT is interpolated: looser bound.
    seq = open_sequence(tum_dir)
    err, coverage, wrong = _photometric_error(seq, 5)
    assert coverage > 0.5 and err < 0.04 and wrong > err
