"""The road plane under a car's camera: its normal from a depth map, and the attitude it holds.

A camera on a car rides at a fixed height and attitude over a locally flat road, so the normal
of the road plane, seen in a frame's depth, is the world's up direction in that camera's frame:
a measurement of the camera's pitch and roll that does not accumulate from frame to frame. A
chain of relative poses does accumulate: a bias of 0.03 deg a frame in pitch (fog's, measured
in jaxvo/pretrained/README.md) is 18 deg after 600 frames. `hold_attitude` is a complementary
filter: each pose's up direction, as the chain puts it into the world, is turned a fraction
`gain` of the way toward the world up that the measured normal gives; the yaw (the rotation
about up) is left alone, and so are the relative translations, which the corrected attitudes
re-chain. Errors of a single normal (a car in the lower image, a kerb) then enter each pose by
`gain` of their size and decay, instead of entering the chain once and staying.

The world's up is the first frame's normal (its camera is the world's frame). An error of it, or
a constant bias of all the normals (a tilt of the network's depth), tilts the whole trajectory
by a fixed rotation, which leaves its relative poses, and so the evaluation's errors, as they
are. (A running mean of the normals mapped into the world would follow the drift it is meant to
stop: with a bias of 0.03 deg a frame it settled at 4.5 deg instead of bias / gain = 1.5.)

Not in the paper. NumPy, host side (the poses are chained on the host, `jaxvo.run.adapt`).
"""

from __future__ import annotations

import numpy as np

GROUND_ROWS = 0.4  # the bottom fraction of the image whose pixels the road plane is fitted to
_IRLS_ITERS = 5
_CUT = 2.0  # Huber threshold of the point-plane distances, in robust standard deviations


def ground_normal(depth: np.ndarray, K: np.ndarray, *, rows: float = GROUND_ROWS) -> np.ndarray | None:
    """`(3,)` unit normal of the plane through the bottom `rows` of a depth map, pointing up
    (camera y is down, so its y component is negative); None where fewer than three of those
    pixels are valid (a non-finite frame's depth).

    The pixels' points `d K^-1 (u + 0.5, v + 0.5, 1)` are fitted by iteratively reweighted total
    least squares: the normal is the least eigenvector of their weighted scatter, the weights
    Huber's on the point-plane distances (so that a car or a kerb in the lower image pulls the
    plane less). The depth's scale does not matter.

    Args:
        depth: `(H, W)` depth (any units; values <= 0 are invalid and left out).
        K: `(3, 3)` intrinsics of the depth map's pixel grid.
    """
    depth = np.asarray(depth, np.float64)
    if depth.ndim != 2:
        raise ValueError(f"depth must be (H, W), got {depth.shape}")
    H, W = depth.shape
    top = int(round((1.0 - rows) * H))
    v, u = np.mgrid[top:H, 0:W]
    d = depth[top:]
    ok = np.isfinite(d) & (d > 0)
    if ok.sum() < 3:
        return None
    K = np.asarray(K, np.float64)
    X = np.stack([(u[ok] + 0.5 - K[0, 2]) / K[0, 0], (v[ok] + 0.5 - K[1, 2]) / K[1, 1],
                  np.ones(int(ok.sum()))], -1) * d[ok][:, None]
    w = np.ones(len(X))
    for _ in range(_IRLS_ITERS):
        c = w @ X / w.sum()
        n = np.linalg.eigh(((X - c) * w[:, None]).T @ (X - c))[1][:, 0]
        r = np.abs((X - c) @ n)
        s = _CUT * 1.4826 * np.median(r) + 1e-12
        w = np.where(r < s, 1.0, s / np.maximum(r, 1e-300))
    return -n if n[1] > 0 else n


def _rotation(axis_angle: np.ndarray) -> np.ndarray:
    """`(3, 3)` rotation of a rotation vector (Rodrigues)."""
    th = float(np.linalg.norm(axis_angle))
    if th < 1e-15:
        return np.eye(3)
    k = axis_angle / th
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(th) * kx + (1.0 - np.cos(th)) * kx @ kx


def hold_attitude(T_w_c: np.ndarray, normal: np.ndarray | None, up: np.ndarray | None,
                  gain: float) -> tuple[np.ndarray, np.ndarray | None]:
    """One step of the filter: a pose as the chain gives it, corrected toward the road's up.

    Args:
        T_w_c: `(4, 4)` the frame's camera-to-world pose, chained from the previous corrected
            pose and the frame's relative pose.
        normal: `(3,)` the frame's road normal in its camera (`ground_normal`); None: no
            measurement, the pose and `up` pass unchanged.
        up: `(3,)` the world's up (None until a frame has a normal: this one's, in the world,
            becomes it).
        gain: the fraction of the angle between the pose's up and the world's up removed (0: the
            pose unchanged; 1: the measured normal is taken as the truth).

    Returns:
        `(T_w_c corrected, up)`; the translation is unchanged, and so is the rotation about up.
    """
    T = np.array(T_w_c, np.float64)
    if normal is None:
        return T, up
    m = T[:3, :3] @ np.asarray(normal, np.float64)  # this frame's up, in the world
    if up is None:
        return T, m / np.linalg.norm(m)
    axis = np.cross(m, up)
    s = float(np.linalg.norm(axis))
    if s > 1e-15:
        T[:3, :3] = _rotation(axis / s * np.arctan2(s, float(m @ up)) * gain) @ T[:3, :3]
    return T, up


def hold_trajectory(T_w_c: np.ndarray, normals, gain: float) -> np.ndarray:
    """`hold_attitude` over a whole trajectory `(T, 4, 4)` with its frames' normals (`(T, 3)`, or
    a list with None where a frame has none): its relative poses re-chained from the first pose,
    each corrected as `jaxvo adapt` corrects them."""
    from jaxvo.poses.se3 import nearest_rigid, relative_poses

    rel = nearest_rigid(relative_poses(T_w_c))
    pose, up = hold_attitude(T_w_c[0], normals[0], None, gain)
    out = [pose]
    for k in range(1, len(T_w_c)):
        pose, up = hold_attitude(out[-1] @ rel[k - 1], normals[k], up, gain)
        out.append(pose)
    return np.stack(out)
