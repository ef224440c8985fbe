"""Everything needed to render one sequence (`Plan`), and rendering a frame of it.

A `Plan` is deterministic in (preset, seed, sequence id, frames, size): the layout, the textures,
the path, the stamps, the per-frame appearance and exposure drift all come from seeded
generators, and per-frame noise from `default_rng([seed, seq, frame])`, so frames can be rendered
in any order, by any number of worker processes, with the same result.
"""

from __future__ import annotations

import dataclasses
import zlib

import numpy as np

from jaxvo.poses import se3
from jaxvo.data.synth import materials, paths, presets, raycast, scene as scene_lib, shade, textures
from jaxvo.data.camera import scale_intrinsics

VERSION = 1  # bump whenever a change alters rendered pixels: it keys the cache
KITTI_T2 = np.array([0.06, 0.0, 0.0])  # P2 = K [I | t2]: cam2 is 6 cm left of cam0, as in KITTI


@dataclasses.dataclass
class Plan:
    """One sequence, ready to render.

    Attributes:
        preset: the Preset.
        seq: sequence id ('00').
        seed: base seed.
        size: (H, W) px.
        K: `(3, 3)` float64 intrinsics at `size`.
        stamps: `(T,)` float64 frame times (s).
        T_w_cam: `(T, 4, 4)` poses of the rendered camera (cam2 for KITTI).
        depth_stamps, T_w_depth: depth frame times and poses (differ from colour only for TUM).
        gt_stamps, gt_poses: the ground truth to write (KITTI: cam0 at `stamps`; TUM: 100 Hz).
        gains: `(T,)` per-frame exposure drift.
        scene, mats, atlas: geometry, resolved materials, textures.
    """

    preset: presets.Preset
    seq: str
    seed: int
    size: tuple[int, int]
    K: np.ndarray
    stamps: np.ndarray
    T_w_cam: np.ndarray
    depth_stamps: np.ndarray
    T_w_depth: np.ndarray
    gt_stamps: np.ndarray
    gt_poses: np.ndarray
    gains: np.ndarray
    scene: scene_lib.Scene
    mats: dict
    atlas: textures.Atlas

    @property
    def num_frames(self) -> int:
        return len(self.stamps)


def seq_number(seq: str) -> int:
    """Integer of a sequence id ('07' -> 7); ValueError for anything else."""
    if not str(seq).isdigit():
        raise ValueError(f"sequence id must be digits like '00', got {seq!r}")
    return int(seq)


def _camera(preset: presets.Preset, size: tuple[int, int]) -> np.ndarray:
    (fx, fy, cx, cy), (h0, w0) = preset.base_camera
    K = np.array([[fx * preset.focal_scale, 0, cx], [0, fy * preset.focal_scale, cy], [0, 0, 1]], np.float64)
    return scale_intrinsics(K, size[1] / w0, size[0] / h0)


def make_plan(preset: presets.Preset | str, seq: str = "00", *, frames: int | None = None, size: tuple[int, int] | None = None, seed: int = 0) -> Plan:
    """Builds the scene, path, stamps and appearance of one sequence.

    Args:
        preset: a Preset or its name.
        seq: sequence id (digits).
        frames: number of frames (default: the preset's).
        size: (H, W) px (default: the preset's).
        seed: base seed.

    Returns:
        the Plan.
    """
    preset = presets.get(preset) if isinstance(preset, str) else preset
    frames = int(frames or preset.frames)
    size = tuple(int(s) for s in (size or preset.size))
    if frames < 1 or min(size) < 8:
        raise ValueError(f"need frames >= 1 and a size of at least 8x8 px, got frames={frames}, size={size}")
    n = seq_number(seq)
    geo = np.random.default_rng([seed, n, zlib.crc32(preset.geometry.encode())])
    look = np.random.default_rng([seed, n, zlib.crc32(preset.name.encode())])
    K = _camera(preset, size)
    if preset.layout == "kitti":
        stamps = np.arange(frames) / preset.fps
        path, xz = paths.drive(geo, stamps[-1] + 1.0)
        scn = scene_lib.town(xz, geo, cam_height=preset.cam_height, dense=preset.geometry == "virtual")
        T_w_c0 = path(stamps)
        T_w_c0[0] = np.eye(4)  # exactly, as KITTI's pose 0
        T_w_cam = T_w_c0 @ se3.from_rt(np.eye(3), -KITTI_T2)
        dstamps, T_w_depth, gt_stamps, gt = stamps, T_w_cam, stamps, T_w_c0
    else:
        lead = 0.5  # s of ground truth before the first frame and after the last
        if preset.geometry == "fr2_desk":
            segs = paths.fr2_desk_keys()
            if n >= len(segs):
                raise ValueError(f"room_fr2desk has sequences 00-{len(segs) - 1:02d}, got {seq!r}")
            path, span = paths.keyframes(segs[n])
            scn, _ = scene_lib.room(geo, around=np.concatenate([s[:, 1:4] for s in segs]), desk_at=_desk_point(np.concatenate(segs)))
        else:
            span = frames / preset.fps + 2 * lead + 1.0
            scn, targets = scene_lib.room(geo)
            path = paths.handheld(geo, span, scn, targets)
        # Stamps as a Kinect gives them: 30 Hz, +-1 ms jitter, a few dropped frames.
        ndrop = frames // 100 + (1 if frames >= 3 else 0)
        slots = np.arange(frames + ndrop)
        slots = np.setdiff1d(slots, look.choice(np.arange(1, frames + ndrop - 1), ndrop, replace=False))
        rel = lead + slots / preset.fps + look.uniform(-1e-3, 1e-3, frames)
        if rel[-1] + lead > span:
            raise ValueError(f"preset {preset.name} sequence {seq} covers {span - 2 * lead:.1f} s, too short for {frames} frames at {preset.fps:g} Hz")
        t0 = 1311868163.0 + 1000.0 * n  # near 1.3e9, as TUM's stamps (exercises float64)
        stamps = t0 + rel
        dstamps = stamps + look.uniform(0, 0.015, frames)
        T_w_cam, T_w_depth = path(rel), path(dstamps - t0)
        gt_rel = np.arange(0.0, rel[-1] + lead, 0.01)
        gt_stamps, gt = t0 + gt_rel, path(gt_rel)
    gains, g = np.ones(frames), 0.0
    for i in range(frames):
        g = 0.98 * g + look.normal(0, presets.appearance_at(preset, i, frames).drift)
        gains[i] = np.exp(g)
    mats = scn.resolve(preset.materials)
    atlas = materials.build(preset.materials, seed)
    return Plan(preset, f"{n:02d}", seed, size, K, stamps, T_w_cam, dstamps, T_w_depth, gt_stamps, gt, gains, scn, mats, atlas)


def _desk_point(keys: np.ndarray) -> np.ndarray:
    """Median (x, y) where the optical axes of a TUM path meet the desk plane z = 0.75 m."""
    R = se3.quat_to_matrix(keys[:, 4:])
    f = R[:, :, 2]
    ok = f[:, 2] < -0.1
    s = (0.75 - keys[ok, 3]) / f[ok, 2]
    hit = keys[ok, 1:3] + s[:, None] * f[ok, :2]
    return np.median(hit, axis=0)


def render_frame(plan: Plan, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Renders frame `i`.

    Returns:
        `(H, W, 3)` uint8 RGB and `(H, W)` float32 z-depth (m, 0 = sky) of the depth frame
        (the same view for KITTI; TUM depth frames have their own stamps and poses).
    """
    H, W = plan.size
    hits = raycast.cast(plan.scene, plan.K, plan.T_w_cam[i], H, W)
    app = presets.appearance_at(plan.preset, i, plan.num_frames)
    rng = np.random.default_rng([plan.seed, int(plan.seq), i, 99])
    rgb = shade.shade(hits, plan.scene, plan.mats, plan.atlas, plan.K[0, 0], app, gain=plan.gains[i], rng=rng)
    if plan.depth_stamps is not plan.stamps:
        hits = raycast.cast(plan.scene, plan.K, plan.T_w_depth[i], H, W)
    depth = np.where(np.isfinite(hits.t), hits.t, 0).astype(np.float32)
    return rgb, depth
