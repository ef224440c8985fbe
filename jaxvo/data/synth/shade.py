"""Shading and camera effects: hits -> albedo -> Lambertian light -> fog -> exposure, tint, noise.

Shading is view-independent (`albedo * (ambient + k max(0, n . sun))`, the sun fixed in the
world), so a static scene satisfies brightness constancy exactly; the post effects (noise,
exposure drift, vignetting) break it on purpose, by an amount set per domain.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxvo.data.synth import textures
from jaxvo.data.synth.raycast import GROUND, SHELL, SKY, Hits
from jaxvo.data.synth.scene import Scene


@dataclasses.dataclass(frozen=True)
class Appearance:
    """Lighting, weather and camera response of a domain. All fields interpolate linearly."""

    sun_elevation: float = 40.0  # deg above the horizon
    sun_azimuth: float = 30.0  # deg about the up axis
    sun: float = 0.75  # direct light strength
    ambient: float = 0.45  # ambient light strength
    sky_zenith: tuple = (0.32, 0.52, 0.88)  # RGB
    sky_horizon: tuple = (0.72, 0.82, 0.95)  # RGB
    fog_density: float = 0.0  # 1/m; 1/25 to 1/40 is fog
    fog_colour: tuple = (0.75, 0.76, 0.78)
    exposure: float = 1.0  # gain
    tint: tuple = (1.0, 1.0, 1.0)  # per-channel white balance
    saturation: float = 1.0
    contrast: float = 1.0  # output power: x ** contrast
    vignette: float = 0.0  # relative darkening at the corners
    noise: float = 1.0 / 255  # Gaussian sigma (in [0, 1] units)
    drift: float = 0.0  # per-frame std of the log-exposure random walk


def blend(a: Appearance, b: Appearance, w: float) -> Appearance:
    """`(1 - w) a + w b`, field by field."""
    out = {}
    for f in dataclasses.fields(Appearance):
        x, y = getattr(a, f.name), getattr(b, f.name)
        out[f.name] = tuple((1 - w) * xi + w * yi for xi, yi in zip(x, y)) if isinstance(x, tuple) else (1 - w) * x + w * y
    return Appearance(**out)


def _sun_vector(scene: Scene, app: Appearance) -> np.ndarray:
    el, az = np.deg2rad(app.sun_elevation), np.deg2rad(app.sun_azimuth)
    h0, h1 = scene.horizontal_axes
    s = np.zeros(3)
    s[scene.up_axis] = scene.up_sign * np.sin(el)
    s[h0], s[h1] = np.cos(el) * np.cos(az), np.cos(el) * np.sin(az)
    return s.astype(np.float32)


def shade(hits: Hits, scene: Scene, mats: dict, atlas: textures.Atlas, fx: float, app: Appearance, *, gain: float = 1.0, rng: np.random.Generator | None = None) -> np.ndarray:
    """Colours every pixel.

    Args:
        hits: primary hits of the frame.
        scene: the scene that was cast against.
        mats: `scene.resolve(set_name)`.
        atlas: the textures of that material set.
        fx: focal length (px), for the mip level.
        app: lighting, weather and camera response.
        gain: this frame's exposure-drift factor.
        rng: noise generator (None: no noise).

    Returns:
        `(H, W, 3)` uint8 RGB.
    """
    H, W = hits.t.shape
    up = scene.up_axis
    out = np.empty((H * W, 3), np.float32)
    obj, face = hits.obj.ravel(), hits.face.ravel().astype(np.int64)
    d = [c.ravel() for c in hits.d]
    norm_d = np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
    hit = np.nonzero(obj != SKY)[0]
    t = hits.t.ravel()[hit]
    dh = [c[hit] for c in d]
    P = [np.float32(hits.origin[a]) + t * dh[a] for a in range(3)]
    o_h, fc = obj[hit], face[hit]
    axis, side = fc // 2, fc % 2
    is_box, is_ground, is_shell = o_h >= 0, o_h == GROUND, o_h == SHELL
    # Material, texture magnification and offset per hit.
    mat = np.zeros(len(hit), np.int64)
    scale = np.ones(len(hit), np.float32)
    off_u, off_v = np.zeros(len(hit), np.float32), np.zeros(len(hit), np.float32)
    b = o_h[is_box]
    mat[is_box] = mats["box"][b]
    scale[is_box] = scene.uv_scale[b]
    var = scene.variant[b]
    off_u[is_box], off_v[is_box] = (var % 251).astype(np.float32), ((var // 251) % 241).astype(np.float32)
    h0, h1 = scene.horizontal_axes
    if scene.raster is not None and is_ground.any():
        c = ((P[h0][is_ground] - scene.raster_origin[0]) / scene.raster_cell).astype(np.int64)
        r = ((P[h1][is_ground] - scene.raster_origin[1]) / scene.raster_cell).astype(np.int64)
        inside = (c >= 0) & (c < scene.raster.shape[1]) & (r >= 0) & (r < scene.raster.shape[0])
        role = np.full(len(c), 1, np.int64)  # verge outside the raster
        role[inside] = scene.raster[r[inside], c[inside]]
        mat[is_ground] = mats["raster_lut"][role]
    if is_shell.any():
        mat[is_shell] = mats["shell"][fc[is_shell]]
    # UVs: vertical faces use (the other horizontal axis, up); horizontal faces use (h0, h1).
    u_axis = np.where(axis == up, h0, np.where(axis == h0, h1, h0))
    v_axis = np.where(axis == up, h1, up)
    u = np.choose(u_axis, P) * (textures.TEXELS_PER_M * scale) + off_u
    v = np.choose(v_axis, P) * (textures.TEXELS_PER_M * scale) + off_v
    cos = np.abs(np.choose(axis, dh)) / norm_d[hit]
    lod = np.log2(np.maximum(t * textures.TEXELS_PER_M * scale / fx, 1e-6)) - 0.5 * np.log2(np.maximum(cos, 0.05))
    albedo = textures.sample(atlas, mat, u, v, lod)
    # Lambertian light; shell normals point into the room.
    sign = np.where(side == 1, 1.0, -1.0).astype(np.float32) * np.where(is_shell, -1.0, 1.0).astype(np.float32)
    sun = _sun_vector(scene, app)
    ndots = sign * sun[axis]
    light = app.ambient + app.sun * np.maximum(ndots, 0)
    ground_level = scene.ground if scene.ground is not None else (scene.shell_lo[up] if scene.shell_lo is not None else 0.0)
    height = scene.up_sign * (P[up] - ground_level)
    vertical = axis != up
    light = light * np.where(vertical, 1 - 0.3 * np.exp(-np.maximum(height, 0) / 0.5), 1.0)
    col = albedo * light[:, None]
    # Sky gradient by elevation; fog by range.
    elev = np.clip(scene.up_sign * d[up] / norm_d, 0, 1)
    zen, hor = np.asarray(app.sky_zenith, np.float32), np.asarray(app.sky_horizon, np.float32)
    sky = hor + (zen - hor) * np.sqrt(elev)[:, None]
    fogc = np.asarray(app.fog_colour, np.float32)
    if app.fog_density > 0:
        f = np.exp(-t * norm_d[hit] * app.fog_density)[:, None]
        col = col * f + fogc * (1 - f)
        w = min(1.0, app.fog_density * 40)
        sky = sky * (1 - w) + fogc * w
    out[:] = sky
    out[hit] = col
    # Camera response.
    out *= app.exposure * gain * np.asarray(app.tint, np.float32)
    if app.saturation != 1.0:
        lum = out @ np.array([0.299, 0.587, 0.114], np.float32)
        out = lum[:, None] + app.saturation * (out - lum[:, None])
    img = np.clip(out, 0, 1).reshape(H, W, 3)
    if app.contrast != 1.0:
        img = img ** np.float32(app.contrast)
    if app.vignette:
        yy, xx = np.mgrid[0:H, 0:W]
        r2 = ((xx - (W - 1) / 2) / (W / 2)) ** 2 + ((yy - (H - 1) / 2) / (H / 2)) ** 2
        img = img * (1 - app.vignette * r2 / 2)[..., None].astype(np.float32)
    if rng is not None and app.noise > 0:
        img = img + rng.normal(0, app.noise, img.shape).astype(np.float32)
    return np.round(np.clip(img, 0, 1) * 255).astype(np.uint8)
