"""The `scale` alignment of every adaptation result, on the real KITTI 00 / S-PTAM and fr2/desk / ORB files.

Two conventions give a monocular trajectory its scale, and they are not the same number:

* jaxvo `--align scale` (the paper's policy, jaxvo's default): both trajectories re-anchored at
  their first pose (positions `R_0^T (t_i - t_0)`), then the least-squares scale
  `s = sum(g . p) / sum(p . p)` with *no* rotation or translation fitted; the estimate is scaled
  about its first pose and placed on the ground truth's first pose.
* evo's `--correct_scale` with `--align` (`evo_ape -as`, and jaxvo `7dof`): Umeyama's Sim(3),
  centroids removed and the best rotation fitted first, `c = trace(D S) / sigma_x^2` with
  `sigma_x^2` the variance of the estimate's positions about their centroid. jaxvo
  `scale_7dof` applies that `c` alone.

On these files: KITTI 00 / S-PTAM `s = 1.010160`, Umeyama `c = 1.004527` (0.56 % apart);
fr2/desk / ORB `s = 0.996243`, `c = 0.997002` (0.08 % apart). `s` also absorbs the first-pose
anchoring (an error at frame 0 moves every re-anchored position), `c` does not. The reference
scales below are computed independently (np.linalg.lstsq; a transcription of evo's
`umeyama_alignment`), not with jaxvo.eval.trajectory.
"""

from __future__ import annotations

import numpy as np
import pytest

from jaxvo.eval.trajectory import align, fit_alignment
from jaxvo.poses.associate import associate


@pytest.fixture(scope="module", params=["kitti00", "fr2desk"])
def pair(request):
    """`(name, est (N, 4, 4), gt (N, 4, 4))`, TUM associated as evaluate_ate.py (0.02 s)."""
    if request.param == "kitti00":
        gt, est = request.getfixturevalue("kitti00")
        return "kitti00", est, gt
    gt, est = request.getfixturevalue("fr2desk")
    ia, ib = associate(gt.stamps, est.stamps, max_dt=0.02).T
    return "fr2desk", est.poses[ib], gt.poses[ia]


def _anchored(poses):
    """Positions relative to the first pose, `R_0^T (t_i - t_0)`, written out."""
    return (poses[:, :3, 3] - poses[0, :3, 3]) @ poses[0, :3, :3]


def _evo_umeyama(x, y, with_scale=True):
    """evo.core.geometry.umeyama_alignment, transcribed: `x`, `y` are `(3, n)`."""
    m, n = x.shape
    mean_x, mean_y = x.mean(axis=1), y.mean(axis=1)
    sigma_x = 1.0 / n * (np.linalg.norm(x - mean_x[:, np.newaxis]) ** 2)
    outer_sum = np.einsum("in,jn->ij", y - mean_y[:, None], x - mean_x[:, None])
    cov_xy = np.multiply(1.0 / n, outer_sum)
    u, d, v = np.linalg.svd(cov_xy)
    s = np.eye(m)
    if np.linalg.det(u) * np.linalg.det(v) < 0.0:
        s[m - 1, m - 1] = -1
    r = u.dot(s).dot(v)
    c = 1 / sigma_x * np.trace(np.diag(d).dot(s)) if with_scale else 1.0
    t = mean_y - np.multiply(c, r.dot(mean_x))
    return r, t, c


# Pinned values of both conventions on the real files (module docstring).
SCALES = {"kitti00": (1.0101600, 1.0045265), "fr2desk": (0.9962429, 0.9970023)}


def test_scale_is_the_least_squares_scale_of_first_pose_anchored_positions(pair):
    name, est, gt = pair
    p, g = _anchored(est), _anchored(gt)
    ref = np.linalg.lstsq(p.reshape(-1, 1), g.reshape(-1), rcond=None)[0][0]
    sim = fit_alignment(est, gt, "scale")
    assert sim.scale == pytest.approx(ref, rel=1e-12)
    assert sim.scale == pytest.approx(SCALES[name][0], abs=1e-6)
    # Applied: scaled about the estimate's first pose, placed on the ground truth's first pose.
    aligned, _ = align(est, gt, "scale")
    expect = gt[0, :3, 3] + (ref * p) @ gt[0, :3, :3].T
    np.testing.assert_allclose(aligned[:, :3, 3], expect, atol=1e-9)
    np.testing.assert_allclose(aligned[0], gt[0], atol=1e-9)


def test_7dof_is_evo_correct_scale_and_differs_from_scale(pair):
    name, est, gt = pair
    r, t, c = _evo_umeyama(est[:, :3, 3].T, gt[:, :3, 3].T)
    sim = fit_alignment(est, gt, "7dof")
    assert sim.scale == pytest.approx(c, rel=1e-10)
    np.testing.assert_allclose(sim.rotation, r, atol=1e-10)
    np.testing.assert_allclose(sim.translation, t, atol=1e-8)
    # evo -as: x -> c R x + t on the positions.
    aligned, _ = align(est, gt, "7dof")
    np.testing.assert_allclose(aligned[:, :3, 3], (c * r @ est[:, :3, 3].T).T + t, atol=1e-8)
    # scale_7dof applies the same c alone (Umeyama's c is unchanged by re-anchoring, up to the
    # file's first rotation being orthonormal to ~1e-7 only: KITTI poses are printed to 6 digits).
    assert fit_alignment(est, gt, "scale_7dof").scale == pytest.approx(c, rel=1e-6)
    assert c == pytest.approx(SCALES[name][1], abs=1e-6)
    # The two conventions are different numbers on real data.
    s = fit_alignment(est, gt, "scale").scale
    assert abs(s - c) / c > 5e-4
