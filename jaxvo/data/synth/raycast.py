"""Ray casting against a box `Scene`: primary hits with exact z-depth.

Rays are `d = R_wc K^-1 [u, v, 1]` for integer pixel coordinates (pixel centres, as OpenCV,
KITTI and TUM); they are left unnormalised, so the hit parameter `t` *is* the z-depth.
Speed comes from culling: per frame only the nearest `max_boxes` boxes within `max_dist` in
front of the camera are tested, each only on the pixels of its projected 2-D bounding rectangle.
Arrays are kept as separate x/y/z planes (reductions over a trailing axis of 3 are slow).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxvo.data.synth.scene import Scene

SKY, GROUND, SHELL = -1, -2, -3  # `obj` codes besides box indices >= 0
_NEAR = 0.05  # m


class Hits(NamedTuple):
    """Per-pixel primary hits, all `(H, W)`.

    t: float32 z-depth (m), inf where the ray escapes (sky).
    obj: int32 box index, or SKY / GROUND / SHELL.
    face: int8 `2 * axis + side` of the face hit (side 1 = the box's max face); ground: up face.
    d: tuple of three float32 ray-direction planes (world frame, camera-z component 1).
    origin: `(3,)` camera centre in the world.
    """

    t: np.ndarray
    obj: np.ndarray
    face: np.ndarray
    d: tuple[np.ndarray, np.ndarray, np.ndarray]
    origin: np.ndarray


def rays(K: np.ndarray, T_w_c: np.ndarray, height: int, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World-frame ray directions `R_wc K^-1 [u, v, 1]`, as three `(H, W)` float32 planes."""
    Kinv = np.linalg.inv(K)
    u = np.arange(width, dtype=np.float64)
    v = np.arange(height, dtype=np.float64)
    cam_x = (Kinv[0, 0] * u[None, :] + Kinv[0, 1] * v[:, None] + Kinv[0, 2])
    cam_y = (Kinv[1, 1] * v[:, None] + Kinv[1, 2]) + 0 * u[None, :]
    R = T_w_c[:3, :3]
    return tuple((R[i, 0] * cam_x + R[i, 1] * cam_y + R[i, 2]).astype(np.float32) for i in range(3))


def _visible_boxes(scene: Scene, K, T_w_c, height, width, max_dist, max_boxes):
    """Indices of boxes to test and their pixel rectangles `(v0, v1, u0, u1)`."""
    if len(scene.lo) == 0:
        return [], []
    o = T_w_c[:3, 3]
    gap = np.maximum(np.maximum(scene.lo - o, o - scene.hi), 0)
    dist = np.linalg.norm(gap, axis=1)
    cand = np.nonzero(dist < max_dist)[0]
    if len(cand) == 0:
        return [], []
    lo, hi = scene.lo[cand].astype(np.float64), scene.hi[cand].astype(np.float64)
    bits = np.array([[(i >> a) & 1 for a in range(3)] for i in range(8)], bool)
    corners = np.where(bits[None], hi[:, None], lo[:, None])  # (M, 8, 3)
    R_cw = T_w_c[:3, :3].T
    pc = (corners - o) @ R_cw.T
    z = pc[..., 2]
    front = (z > _NEAR).any(1)
    straddle = (z <= _NEAR).any(1)
    zs = np.maximum(z, _NEAR)
    u = K[0, 0] * pc[..., 0] / zs + K[0, 1] * pc[..., 1] / zs + K[0, 2]
    v = K[1, 1] * pc[..., 1] / zs + K[1, 2]
    u0 = np.where(straddle, 0, np.floor(u.min(1)) - 1).clip(0, width)
    u1 = np.where(straddle, width, np.ceil(u.max(1)) + 2).clip(0, width)
    v0 = np.where(straddle, 0, np.floor(v.min(1)) - 1).clip(0, height)
    v1 = np.where(straddle, height, np.ceil(v.max(1)) + 2).clip(0, height)
    keep = front & (u1 > u0) & (v1 > v0)
    order = np.argsort(dist[cand][keep], kind="stable")[:max_boxes]
    idx = np.nonzero(keep)[0][order]
    rects = np.stack([v0[idx], v1[idx], u0[idx], u1[idx]], 1).astype(int)
    return cand[idx].tolist(), rects.tolist()


def cast(scene: Scene, K: np.ndarray, T_w_c: np.ndarray, height: int, width: int, *, max_dist: float = 150.0, max_boxes: int = 64) -> Hits:
    """Primary visibility of every pixel.

    Args:
        scene: the box world.
        K: `(3, 3)` intrinsics (px) at the rendered resolution.
        T_w_c: `(4, 4)` camera-to-world pose.
        height, width: image size (px).
        max_dist: boxes farther than this (m) are culled.
        max_boxes: at most this many (nearest) boxes are tested.

    Returns:
        Hits.
    """
    d = rays(K, T_w_c, height, width)
    o = T_w_c[:3, 3].astype(np.float64)
    with np.errstate(divide="ignore"):
        inv = [np.float32(1.0) / np.where(np.abs(di) < 1e-12, np.float32(1e-12), di) for di in d]
    t = np.full((height, width), np.inf, np.float32)
    obj = np.full((height, width), SKY, np.int32)
    face = np.zeros((height, width), np.int8)
    up = scene.up_axis
    if scene.ground is not None:
        # Ground plane coordinate[up] == ground, reached when moving "down" (against up_sign).
        down = -scene.up_sign * d[up]
        tg = (scene.ground - o[up]) * inv[up]
        hit = (down > 1e-6) & (tg > _NEAR)
        t[hit] = tg[hit]
        obj[hit] = GROUND
        face[hit] = 2 * up + (1 if scene.up_sign > 0 else 0)
    if scene.shell_lo is not None:
        ts = []
        for a in range(3):
            bound = np.where(d[a] > 0, np.float32(scene.shell_hi[a]), np.float32(scene.shell_lo[a]))
            ts.append((bound - np.float32(o[a])) * inv[a])
        tmin = np.minimum(np.minimum(ts[0], ts[1]), ts[2])
        axis = np.where(tmin == ts[0], 0, np.where(tmin == ts[1], 1, 2))
        pos = np.choose(axis, d) > 0
        hit = tmin < t
        t[hit] = tmin[hit]
        obj[hit] = SHELL
        face[hit] = (2 * axis + pos)[hit]
    of = o.astype(np.float32)
    for b, (v0, v1, u0, u1) in zip(*_visible_boxes(scene, K, T_w_c, height, width, max_dist, max_boxes)):
        sl = (slice(v0, v1), slice(u0, u1))
        tn = tf = None
        ax = None
        for a in range(3):
            t1 = (scene.lo[b, a] - of[a]) * inv[a][sl]
            t2 = (scene.hi[b, a] - of[a]) * inv[a][sl]
            lo_t, hi_t = np.minimum(t1, t2), np.maximum(t1, t2)
            if tn is None:
                tn, tf, ax = lo_t, hi_t, np.zeros(lo_t.shape, np.int8)
            else:
                bigger = lo_t > tn
                tn = np.where(bigger, lo_t, tn)
                ax = np.where(bigger, np.int8(a), ax)
                tf = np.minimum(tf, hi_t)
        tsub = t[sl]
        hit = (tn <= tf) & (tn > _NEAR) & (tn < tsub)
        if not hit.any():
            continue
        tsub[hit] = tn[hit]
        obj[sl][hit] = b
        # Entering through the min face when moving +axis, else the max face.
        dax = np.choose(ax, [d[0][sl], d[1][sl], d[2][sl]])
        face[sl][hit] = (2 * ax + (dax < 0))[hit]
    return Hits(t, obj, face, d, o)
