"""Camera paths as continuous functions of time: `path(t) -> (T, 4, 4)` poses `T_world_cam`.

* `drive`: planar KITTI-like driving (x right, y down, z forward), straights, 90-degree turns and
  S-curves, Ornstein-Uhlenbeck speed, suspension pitch/roll and height jitter; pose(0) = I.
* `handheld`: a smooth 6-DoF walk in a room (z up): cubic B-splines through free-space control
  points and through look-at targets, plus roll noise.
* `fr2_desk`: the real TUM freiburg2/desk ground-truth path (subsampled to 10 Hz, shipped in
  `paths/`, CC BY 4.0), interpolated (Catmull-Rom positions, slerp rotations).

Being continuous, a path gives exact ground truth at any rate (TUM's 100 Hz groundtruth.txt)
and at any stamp (a depth frame offset from its colour frame).
"""

from __future__ import annotations

import gzip
from importlib import resources
from typing import Callable

import numpy as np

from jaxvo.data.synth import scene as scene_lib
from jaxvo.poses import se3

Path = Callable[[np.ndarray], np.ndarray]


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([c, z, s, z, o, z, -s, z, c], -1).reshape(a.shape + (3, 3))


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([o, z, z, z, c, -s, z, s, c], -1).reshape(a.shape + (3, 3))


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([c, -s, z, s, c, z, z, z, o], -1).reshape(a.shape + (3, 3))


def drive(rng: np.random.Generator, duration: float) -> tuple[Path, np.ndarray]:
    """A planar driving path.

    Args:
        rng: random generator (consumed).
        duration: seconds the path must cover.

    Returns:
        `path(t)` and the `(P, 2)` dense (x, z) centreline, for laying out the town around it.
    """
    ds = 0.1
    curv: list[np.ndarray] = []
    length_needed = duration * 12.0 + 50
    pos, heading, total = np.zeros(2), 0.0, 0.0
    while total < length_needed:
        curv.append(np.zeros(int(rng.uniform(40, 150) / ds)))
        r = rng.uniform(10, 30)
        kind = rng.random()
        if kind < 0.7:  # a 90-degree turn, biased back towards the origin when far away
            right = np.array([np.cos(heading), -np.sin(heading)])
            far = np.linalg.norm(pos) > 250
            sgn = -np.sign(right @ pos) if far and rng.random() < 0.85 else rng.choice([-1.0, 1.0])
            arc = np.full(int(round(r * np.pi / 2 / ds)), sgn / r)
            arc *= (np.pi / 2) / (np.abs(arc).sum() * ds)  # exactly 90 degrees
            curv.append(arc)
        else:  # an S-curve: a lateral shift that keeps the heading
            a = np.deg2rad(rng.uniform(10, 25))
            n = int(round(r * 2 * a / ds))
            s = rng.choice([-1.0, 1.0])
            curv += [np.full(n, s / (2 * r)), np.full(n, -s / (2 * r))]
        k = np.concatenate(curv)
        psi = np.concatenate([[0.0], np.cumsum(k) * ds])
        heading = psi[-1]
        pos = np.array([np.sum(np.sin(psi)) * ds, np.sum(np.cos(psi)) * ds])
        total = len(k) * ds
    kappa = np.concatenate(curv)
    psi = np.concatenate([[0.0], np.cumsum(kappa) * ds])
    xz = np.stack([np.concatenate([[0.0], np.cumsum(np.sin(psi[:-1]) * ds)]), np.concatenate([[0.0], np.cumsum(np.cos(psi[:-1]) * ds)])], 1)
    s_grid = np.arange(len(psi)) * ds
    # Speed: OU process around a per-sequence cruise speed, slower in curves (lateral accel <= 3).
    dt = 0.01
    steps = int(duration / dt) + 2
    mu = rng.uniform(6, 10)
    v, s, svals = mu, 0.0, np.empty(steps)
    noise = rng.normal(0, 1, steps)
    kabs = np.abs(kappa)
    for i in range(steps):
        svals[i] = s
        kk = kabs[min(int(s / ds), len(kabs) - 1)]
        vmax = np.sqrt(3.0 / kk) if kk > 0 else 12.0
        v += 0.3 * (mu - v) * dt + 1.2 * np.sqrt(dt) * noise[i]
        v = float(np.clip(v, 3, 12))
        s += min(v, max(vmax, 3.0)) * dt
    t_grid = np.arange(steps) * dt
    f_p, f_r, f_h = rng.uniform(1, 2, 3)
    ph = rng.uniform(0, 2 * np.pi, 3)
    amp = np.deg2rad(0.5)

    def path(t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, np.float64)
        s_t = np.interp(t, t_grid, svals)
        x, z = np.interp(s_t, s_grid, xz[:, 0]), np.interp(s_t, s_grid, xz[:, 1])
        yaw = np.interp(s_t, s_grid, psi)
        pitch = amp * (np.sin(2 * np.pi * f_p * t + ph[0]) - np.sin(ph[0]))
        roll = amp * (np.sin(2 * np.pi * f_r * t + ph[1]) - np.sin(ph[1]))
        y = 0.02 * (np.sin(2 * np.pi * f_h * t + ph[2]) - np.sin(ph[2]))
        R = _rot_y(yaw) @ _rot_x(pitch) @ _rot_z(roll)
        return se3.from_rt(R, np.stack([x, y, z], -1))

    s_end = svals[-1] + 20
    return path, xz[: int(s_end / ds) + 1]


def _bspline(ctrl: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Uniform cubic B-spline through `(C, D)` control points at parameters `u` in [0, C - 3)."""
    i = np.clip(np.floor(u).astype(int), 0, len(ctrl) - 4)
    f = (u - i)[:, None]
    b0 = (1 - f) ** 3 / 6
    b1 = (3 * f**3 - 6 * f**2 + 4) / 6
    b2 = (-3 * f**3 + 3 * f**2 + 3 * f + 1) / 6
    b3 = f**3 / 6
    return b0 * ctrl[i] + b1 * ctrl[i + 1] + b2 * ctrl[i + 2] + b3 * ctrl[i + 3]


def look_at(eye: np.ndarray, target: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """`(T, 3, 3)` camera-to-world rotations looking from `eye` to `target` (x right, y down)."""
    f = target - eye
    f /= np.linalg.norm(f, axis=-1, keepdims=True)
    x = np.cross(f, np.asarray(up, np.float64))
    x /= np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-9)
    y = np.cross(f, x)
    return np.stack([x, y, f], -1)


def handheld(rng: np.random.Generator, duration: float, room: scene_lib.Scene, targets: np.ndarray) -> Path:
    """A 6-DoF handheld path in a room: 0.1-0.6 m/s, look-at targets on the furniture."""
    knot = 1.0  # s between control points
    n = int(np.ceil(duration / knot)) + 4
    lo, hi = room.shell_lo.astype(float), room.shell_hi.astype(float)
    pts = [np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2 - 0.2 * (hi[1] - lo[1]), 1.4])]
    for _ in range(100):  # start somewhere with clearance
        if scene_lib.clearance(room, pts[0][None])[0] >= 0.6:
            break
        pts[0] = np.array([rng.uniform(lo[0] + 1, hi[0] - 1), rng.uniform(lo[1] + 1, hi[1] - 1), rng.uniform(1.1, 1.7)])
    heading = rng.uniform(0, 2 * np.pi)
    for _ in range(n - 1):
        p = pts[-1]
        for _ in range(60):
            heading += rng.normal(0, 0.8)
            step = rng.uniform(0.1, 0.6)
            cand = p + step * np.array([np.cos(heading), np.sin(heading), 0]) + [0, 0, rng.normal(0, 0.08)]
            cand[2] = np.clip(cand[2], 0.9, 1.9)
            if scene_lib.clearance(room, cand[None])[0] >= 0.4:
                p = cand
                break
        pts.append(p)
    ctrl = np.asarray(pts)
    tgt, cur = [], int(rng.integers(len(targets)))
    for k in range(n):
        if k and rng.random() < 0.3:
            near = np.argsort(np.linalg.norm(targets - targets[cur], axis=1))[1:4]
            cur = int(rng.choice(near)) if len(near) else cur
        tgt.append(targets[cur] + rng.normal(0, 0.15, 3))
    tgt = np.asarray(tgt)
    # Keep each target at least 0.8 m ahead of its eye.
    away = tgt - ctrl
    dist = np.linalg.norm(away, axis=1, keepdims=True)
    tgt = np.where(dist < 0.8, ctrl + away / np.maximum(dist, 1e-6) * 0.8, tgt)
    fr = rng.uniform(0.2, 0.5, 2)
    ph = rng.uniform(0, 2 * np.pi, 2)

    def path(t: np.ndarray) -> np.ndarray:
        u = np.asarray(t, np.float64) / knot
        eye, at = _bspline(ctrl, u), _bspline(tgt, u)
        roll = np.deg2rad(3) * (np.sin(2 * np.pi * fr[0] * u + ph[0]) + 0.5 * np.sin(2 * np.pi * fr[1] * 2.3 * u + ph[1]))
        return se3.from_rt(look_at(eye, at) @ _rot_z(roll), eye)

    return path


def fr2_desk_keys() -> list[np.ndarray]:
    """The shipped 10 Hz fr2/desk keys, split at mocap gaps > 0.5 s: a list of `(M, 8)` arrays
    (`stamp tx ty tz qx qy qz qw`), longest first, segments shorter than 5 s dropped."""
    ref = resources.files("jaxvo.data.synth") / "paths" / "fr2_desk_10hz.txt.gz"
    with ref.open("rb") as fh, gzip.open(fh, "rt") as f:
        keys = np.loadtxt(f)
    cut = np.nonzero(np.diff(keys[:, 0]) > 0.5)[0] + 1
    segs = [s for s in np.split(keys, cut) if s[-1, 0] - s[0, 0] >= 5.0]
    return sorted(segs, key=lambda s: -(s[-1, 0] - s[0, 0]))


def keyframes(keys: np.ndarray) -> tuple[Path, float]:
    """Interpolating path through `(M, 8)` TUM keys; time 0 is the first key.

    Returns:
        `path(t)` and the duration (s) it covers.
    """
    t0 = keys[0, 0]
    grid = np.arange(0.0, keys[-1, 0] - t0, 0.1)
    reg = se3.interpolate(keys[:, 0] - t0, keys[:, 1:4], keys[:, 4:], grid)  # regular 10 Hz
    p = reg[:, :3, 3]
    q = se3.matrix_to_quat(reg[:, :3, :3])
    pp = np.concatenate([p[:1], p, p[-1:]])

    def path(t: np.ndarray) -> np.ndarray:
        u = np.clip(np.asarray(t, np.float64) / 0.1, 0, len(grid) - 1.000001)
        i = np.floor(u).astype(int)
        f = (u - i)[:, None]
        p0, p1, p2, p3 = pp[i], pp[i + 1], pp[i + 2], pp[np.minimum(i + 3, len(pp) - 1)]
        pos = 0.5 * (2 * p1 + (-p0 + p2) * f + (2 * p0 - 5 * p1 + 4 * p2 - p3) * f**2 + (-p0 + 3 * p1 - 3 * p2 + p3) * f**3)
        j = np.minimum(i + 1, len(q) - 1)
        return se3.from_rt(se3.quat_to_matrix(se3.slerp(q[i], q[j], f[:, 0])), pos)

    return path, float(grid[-1])
