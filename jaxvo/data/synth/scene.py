"""Static scenes: an axis-aligned box world over a ground plane or inside a room shell.

Geometry only: every surface carries a material *role* (`road`, `building`, `poster`...) and a
variant number; `Scene.resolve(set_name)` turns them into atlas indices of a material set, so
one layout can be rendered in several visual domains. World axes are those of the camera path:
KITTI-like worlds have y down (ground at `+cam_height`), TUM-like rooms have z up (floor z = 0).
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from jaxvo.data.synth import materials

ROLES = ("road", "verge", "sidewalk", "building", "car", "pole", "floor", "wall", "ceiling", "wood", "dark", "poster", "clutter")
_R = {name: i for i, name in enumerate(ROLES)}


@dataclasses.dataclass
class Scene:
    """A box world.

    Attributes:
        lo, hi: `(N, 3)` float32 box corners (m).
        role, variant: `(N,)` int material role index (into ROLES) and variant per box.
        uv_scale: `(N,)` float32 texture magnification (1 = `TEXELS_PER_M`); posters use more.
        up_axis, up_sign: the world "up" direction is `up_sign * e[up_axis]`.
        ground: coordinate of the ground plane along `up_axis`, or None (room shell instead).
        raster: `(R, C)` uint8 ground role per cell (road / sidewalk / verge), or None.
        raster_origin: world coordinates of cell (0, 0) along the two horizontal axes.
        raster_cell: raster cell size (m).
        shell_lo, shell_hi: `(3,)` room shell corners, or None; `shell_role` `(6,)`, `shell_variant`
            `(6,)` for the faces indexed `2 * axis + (1 if the positive face)`.
    """

    lo: np.ndarray
    hi: np.ndarray
    role: np.ndarray
    variant: np.ndarray
    uv_scale: np.ndarray
    up_axis: int
    up_sign: float
    ground: float | None = None
    raster: np.ndarray | None = None
    raster_origin: tuple[float, float] = (0.0, 0.0)
    raster_cell: float = 0.5
    shell_lo: np.ndarray | None = None
    shell_hi: np.ndarray | None = None
    shell_role: np.ndarray | None = None
    shell_variant: np.ndarray | None = None

    @property
    def horizontal_axes(self) -> tuple[int, int]:
        return tuple(a for a in range(3) if a != self.up_axis)

    def resolve(self, set_name: str) -> dict[str, np.ndarray]:
        """Atlas material indices of this scene's surfaces under material set `set_name`.

        Returns:
            dict with `box` `(N,)`, `raster_lut` `(len(ROLES),)` (role -> material) and `shell` `(6,)`.
        """
        table = materials.roles(set_name)

        def pick(role: int, variant: int) -> int:
            group = table.get(ROLES[role]) or next(iter(table.values()))
            return group[int(variant) % len(group)]

        box = np.array([pick(r, v) for r, v in zip(self.role, self.variant)], np.int64)
        lut = np.array([pick(r, 0) if ROLES[r] in table else 0 for r in range(len(ROLES))], np.int64)
        shell = None
        if self.shell_role is not None:
            shell = np.array([pick(r, v) for r, v in zip(self.shell_role, self.shell_variant)], np.int64)
        return {"box": box, "raster_lut": lut, "shell": shell}


def _boxes(items: list[tuple]) -> dict[str, np.ndarray]:
    """Stacks (lo, hi, role_name, variant, uv_scale) tuples into Scene arrays."""
    if not items:
        z = np.zeros((0, 3), np.float32)
        return {"lo": z, "hi": z.copy(), "role": np.zeros(0, np.int64), "variant": np.zeros(0, np.int64), "uv_scale": np.zeros(0, np.float32)}
    lo, hi, role, var, sc = zip(*items)
    return {
        "lo": np.asarray(lo, np.float32),
        "hi": np.asarray(hi, np.float32),
        "role": np.array([_R[r] for r in role], np.int64),
        "variant": np.asarray(var, np.int64),
        "uv_scale": np.asarray(sc, np.float32),
    }


def town(path_xz: np.ndarray, rng: np.random.Generator, *, cam_height: float = 1.65, dense: bool = False) -> Scene:
    """A KITTI-like street scene around a planar driving path (world y down).

    Args:
        path_xz: `(P, 2)` densely sampled camera positions (x, z) in metres.
        rng: random generator (consumed).
        cam_height: camera height above the ground (m); the ground is the plane y = cam_height.
        dense: the "virtual" (Carla-like) variant: a denser, taller city.

    Returns:
        the Scene.
    """
    cell, margin = 0.5, 60.0
    x0, z0 = path_xz.min(0) - margin
    x1, z1 = path_xz.max(0) + margin
    cols, rows = int(np.ceil((x1 - x0) / cell)), int(np.ceil((z1 - z0) / cell))
    canvas = np.full((rows, cols), 255, np.uint8)
    pts = np.round((path_xz - [x0, z0]) / cell).astype(np.int32)
    cv2.polylines(canvas, [pts.reshape(-1, 1, 2)], False, 0, 1)
    dist = cv2.distanceTransform(canvas, cv2.DIST_L2, 5) * cell  # m from the centreline
    raster = np.where(dist < 6.0, _R["road"], np.where(dist < 7.5, _R["sidewalk"], _R["verge"])).astype(np.uint8)

    def dist_at(x, z):
        c = np.clip(((x - x0) / cell).astype(int), 0, cols - 1)
        r = np.clip(((z - z0) / cell).astype(int), 0, rows - 1)
        return dist[r, c]

    # Path length and heading, for placing things alongside it.
    seg = np.diff(path_xz, axis=0)
    seglen = np.linalg.norm(seg, axis=1)
    length = float(seglen.sum())
    cum = np.concatenate([[0.0], np.cumsum(seglen)])
    items: list[tuple] = []
    g = cam_height  # ground plane coordinate (y down)

    # Buildings: one per 120 m^2 (80 when dense) of a 7.5-45 m band on both sides.
    n = int(2 * length * 37.5 / (80.0 if dense else 120.0))
    s = rng.uniform(0, length, n)
    k = np.clip(np.searchsorted(cum, s) - 1, 0, len(seg) - 1)
    tangent = seg[k] / np.maximum(seglen[k], 1e-9)[:, None]
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], 1)
    side = rng.choice([-1.0, 1.0], n)
    w, d = rng.uniform(4, 18, n), rng.uniform(4, 18, n)
    lateral = 8.0 + rng.uniform(0, 37, n) + 0.5 * np.maximum(w, d)
    centre = path_xz[k] + normal * (side * lateral)[:, None]
    height = rng.uniform(6, 30, n) if dense else rng.uniform(3, 18, n)
    # Reject footprints that reach within 7.5 m of the road centreline (checked on a 5x5 grid).
    ok = np.ones(n, bool)
    for fx in np.linspace(-0.5, 0.5, 5):
        for fz in np.linspace(-0.5, 0.5, 5):
            ok &= dist_at(centre[:, 0] + fx * w, centre[:, 1] + fz * d) >= 7.5
    for i in np.nonzero(ok)[0]:
        cx, cz = centre[i]
        lo = (cx - w[i] / 2, g - height[i], cz - d[i] / 2)
        hi = (cx + w[i] / 2, g, cz + d[i] / 2)
        items.append((lo, hi, "building", int(rng.integers(1 << 30)), 1.0))

    # Parked cars and poles along straight, axis-aligned stretches.
    for s0 in np.arange(10.0, length, 12.0):
        i = min(int(np.searchsorted(cum, s0)), len(seg) - 1)
        t = seg[i] / max(seglen[i], 1e-9)
        if min(abs(t[0]), abs(t[1])) > 0.05:
            continue
        nrm = np.array([-t[1], t[0]])
        along_x = abs(t[0]) > abs(t[1])
        if rng.random() < 0.45:
            c = path_xz[i] + nrm * rng.choice([-1, 1]) * rng.uniform(4.4, 5.0)
            hl, hw = (2.1, 0.9) if along_x else (0.9, 2.1)
            items.append(((c[0] - hl, g - rng.uniform(1.4, 1.7), c[1] - hw), (c[0] + hl, g - 0.15, c[1] + hw), "car", int(rng.integers(1 << 30)), 1.0))
        if int(s0) % 24 == 10:
            for sd in (-1, 1):
                c = path_xz[i] + nrm * sd * 6.9
                items.append(((c[0] - 0.12, g - 5.0, c[1] - 0.12), (c[0] + 0.12, g, c[1] + 0.12), "pole", 0, 1.0))
    return Scene(**_boxes(items), up_axis=1, up_sign=-1.0, ground=g, raster=raster, raster_origin=(float(x0), float(z0)), raster_cell=cell)


def room(rng: np.random.Generator, *, around: np.ndarray | None = None, desk_at: np.ndarray | None = None) -> tuple[Scene, np.ndarray]:
    """A TUM-like office room (world z up, floor at z = 0) with furniture.

    Args:
        rng: random generator (consumed).
        around: optional `(P, 3)` camera positions the room must enclose (real TUM paths).
        desk_at: optional `(2,)` (x, y) desk centre; otherwise placed against a wall.

    Returns:
        the Scene and `(M, 3)` look-at targets (centres of furniture) for handheld paths.
    """
    if around is None:
        size = np.array([rng.uniform(4, 8), rng.uniform(4, 10)])
        lo_xy, hi_xy = -size / 2, size / 2
        h = rng.uniform(2.5, 3.0)
    else:
        lo_xy = around[:, :2].min(0) - rng.uniform(1.5, 2.5, 2)
        hi_xy = around[:, :2].max(0) + rng.uniform(1.5, 2.5, 2)
        h = max(rng.uniform(2.5, 3.0), float(around[:, 2].max()) + 0.8)
    if desk_at is None:
        desk_at = np.array([rng.uniform(lo_xy[0] + 1.2, hi_xy[0] - 1.2), lo_xy[1] + 0.45])
    items: list[tuple] = []
    targets = []

    def box(c, half, role, var=None, scale=1.0):
        c, half = np.asarray(c, float), np.asarray(half, float)
        items.append((c - half, c + half, role, int(rng.integers(1 << 30)) if var is None else var, scale))

    dx, dy = desk_at
    box((dx, dy, 0.74), (0.8, 0.4, 0.02), "wood", 0)  # desk top
    for sx in (-1, 1):
        for sy in (-1, 1):
            box((dx + sx * 0.74, dy + sy * 0.34, 0.36), (0.03, 0.03, 0.36), "dark")
    box((dx - 0.25, dy + 0.15, 0.96), (0.28, 0.03, 0.2), "dark")  # monitor
    box((dx + 0.1, dy - 0.15, 0.77), (0.22, 0.08, 0.012), "clutter")  # keyboard
    targets.append((dx, dy, 0.8))
    for _ in range(rng.integers(3, 8)):  # clutter on the desk
        c = (dx + rng.uniform(-0.7, 0.7), dy + rng.uniform(-0.3, 0.3), 0)
        half = rng.uniform(0.04, 0.15, 3)
        box((c[0], c[1], 0.76 + half[2]), half, "clutter")
    box((dx + 0.2, dy - 0.75, 0.45), (0.25, 0.25, 0.03), "wood", 1)  # chair
    box((dx + 0.2, dy - 0.98, 0.75), (0.25, 0.03, 0.3), "wood", 1)
    # Shelves and cabinets against the walls, posters on them.
    walls = [(0, lo_xy[0], +1), (0, hi_xy[0], -1), (1, lo_xy[1], +1), (1, hi_xy[1], -1)]
    for axis, coord, inward in walls:
        other = 1 - axis
        span = (lo_xy[other] + 0.8, hi_xy[other] - 0.8)
        for _ in range(rng.integers(0, 3)):
            depth, width, tall = rng.uniform(0.3, 0.5), rng.uniform(0.5, 1.2), rng.uniform(0.8, 2.0)
            c = np.zeros(3)
            c[axis] = coord + inward * depth / 2
            c[other] = rng.uniform(*span)
            c[2] = tall / 2
            half = np.zeros(3)
            half[axis], half[other], half[2] = depth / 2, width / 2, tall / 2
            box(c, half, "wood")
            targets.append(tuple(c))
        for _ in range(rng.integers(1, 3)):
            pw, ph = rng.uniform(0.5, 1.0), rng.uniform(0.6, 1.0)
            c = np.zeros(3)
            c[axis] = coord + inward * 0.01
            c[other] = rng.uniform(*span)
            c[2] = rng.uniform(1.2, 1.9)
            half = np.zeros(3)
            half[axis], half[other], half[2] = 0.006, pw / 2, ph / 2
            box(c, half, "poster", scale=8.0 / max(pw, ph))
            targets.append(tuple(c))
    shell_role = np.array([_R["wall"]] * 4 + [_R["floor"], _R["ceiling"]], np.int64)
    wall_var = int(rng.integers(1 << 30))
    shell_var = np.array([wall_var, wall_var, wall_var + 1, wall_var + 1, int(rng.integers(2)), 0], np.int64)
    scene = Scene(
        **_boxes(items),
        up_axis=2,
        up_sign=1.0,
        shell_lo=np.array([lo_xy[0], lo_xy[1], 0.0], np.float32),
        shell_hi=np.array([hi_xy[0], hi_xy[1], h], np.float32),
        shell_role=shell_role,
        shell_variant=shell_var,
    )
    return scene, np.asarray(targets, np.float64)


def clearance(scene: Scene, points: np.ndarray) -> np.ndarray:
    """Distance (m) from each of `(P, 3)` points to the nearest box or shell wall."""
    d = np.full(len(points), np.inf)
    if len(scene.lo):
        gap = np.maximum(np.maximum(scene.lo[None] - points[:, None], points[:, None] - scene.hi[None]), 0)
        d = np.linalg.norm(gap, axis=2).min(1)
    if scene.shell_lo is not None:
        d = np.minimum(d, np.minimum(points - scene.shell_lo, scene.shell_hi - points).min(1))
    return d
