"""Procedural tileable textures, their mip pyramids, and trilinear sampling.

Every material is a 256x256 RGB albedo tile at `TEXELS_PER_M` texels per metre, built from
periodic value noise (so it tiles without seams) and a per-material pattern (brick, facade
windows, planks, paving...). All tiles and their mip levels are packed in one flat `Atlas`
so that a single vectorised gather shades every pixel of a frame whatever its material.
Sampling is trilinear (bilinear within two mip levels): appearance then changes smoothly
with distance, which keeps brightness constancy for the photometric loss.
"""

from __future__ import annotations

from typing import NamedTuple

import cv2
import numpy as np

TILE = 256  # texels per tile side
LEVELS = 9  # 256, 128, ..., 1
TEXELS_PER_M = 32.0  # world-space texture density (a tile is 8 m)


class Atlas(NamedTuple):
    """All material mip pyramids packed in one array.

    texels: `(N, 3)` float32 linear albedo in [0, 1].
    base: `(M, LEVELS)` int64 offset of level `l` of material `m` in `texels`.
    """

    texels: np.ndarray
    base: np.ndarray


def value_noise(rng: np.random.Generator, octaves: int, base_cells: int = 4, persistence: float = 0.55) -> np.ndarray:
    """Periodic fractal value noise.

    Args:
        rng: random generator (consumed).
        octaves: number of octaves; octave `o` has `base_cells * 2**o` cells per tile side.
        base_cells: cells of the coarsest octave.
        persistence: amplitude ratio between successive octaves.

    Returns:
        `(TILE, TILE)` float32 in [0, 1], tileable.
    """
    out = np.zeros((TILE, TILE), np.float32)
    amp, total = 1.0, 0.0
    for o in range(octaves):
        n = min(base_cells * 2**o, TILE)
        grid = rng.random((n, n)).astype(np.float32)
        # Tile 3x3 then crop the middle: a periodic bicubic upsampling.
        big = cv2.resize(np.tile(grid, (3, 3)), (3 * TILE, 3 * TILE), interpolation=cv2.INTER_CUBIC)
        out += amp * big[TILE : 2 * TILE, TILE : 2 * TILE]
        total += amp
        amp *= persistence
    out /= total
    lo, hi = np.percentile(out, [1, 99])
    return np.clip((out - lo) / max(hi - lo, 1e-6), 0, 1)


def _lerp(c0, c1, x: np.ndarray) -> np.ndarray:
    c0, c1 = np.asarray(c0, np.float32), np.asarray(c1, np.float32)
    return c0 + (c1 - c0) * x[..., None]


def _grid_lines(period: int, width: int, offset_rows: int = 0) -> np.ndarray:
    """1 on lines every `period` texels (both axes), 0 elsewhere."""
    i = np.arange(TILE)
    rows = ((i + offset_rows) % period) < width
    cols = (i % period) < width
    return (rows[:, None] | cols[None, :]).astype(np.float32)


def make_texture(kind: str, c0, c1, rng: np.random.Generator, octaves: int = 6) -> np.ndarray:
    """One material tile.

    Args:
        kind: pattern: 'noise', 'speckle', 'brick', 'facade', 'paving', 'planks', 'poster', 'flat'.
        c0, c1: the two palette colours (RGB in [0, 1]) that the noise blends between.
        rng: random generator (consumed).
        octaves: noise octaves (fewer gives the flat "virtual" look).

    Returns:
        `(TILE, TILE, 3)` float32 albedo in [0, 1].
    """
    n = value_noise(rng, octaves)
    if kind == "flat":
        tex = _lerp(c0, c1, 0.35 * value_noise(rng, max(1, octaves), base_cells=2))
    elif kind == "noise":
        tex = _lerp(c0, c1, n)
    elif kind == "speckle":  # asphalt / carpet: coarse noise plus fine grain
        fine = rng.random((TILE, TILE)).astype(np.float32)
        tex = _lerp(c0, c1, 0.6 * n + 0.4 * cv2.GaussianBlur(fine, (3, 3), 0.7))
    elif kind == "brick":  # 0.25 m rows of 0.5 m bricks, staggered, 1-texel mortar
        rows, cols = np.meshgrid(np.arange(TILE), np.arange(TILE), indexing="ij")
        r = rows // 8
        shift = (r % 2) * 8
        b = (cols + shift) // 16
        ids = (r * 131 + b * 17) % 97
        per = rng.random(97).astype(np.float32)[ids]
        mortar = ((rows % 8) == 0) | (((cols + shift) % 16) == 0)
        tex = _lerp(c0, c1, 0.55 * per + 0.45 * n)
        tex[mortar] = 0.5 * tex[mortar] + 0.5 * np.float32(0.78)
    elif kind == "facade":  # 2 m window grid on noisy concrete
        tex = _lerp(c0, c1, n)
        i = np.arange(TILE) % 64
        win = ((i[:, None] > 16) & (i[:, None] < 52)) & ((i[None, :] > 14) & (i[None, :] < 50))
        glass = _lerp((0.08, 0.1, 0.14), (0.3, 0.36, 0.42), value_noise(rng, 3))
        tex[win] = glass[win]
        frame = win ^ cv2.dilate(win.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        tex[frame] *= 0.55
    elif kind == "paving":  # 1 m slabs
        tex = _lerp(c0, c1, n)
        tex *= 1.0 - 0.35 * _grid_lines(32, 1)[..., None]
    elif kind == "planks":  # 0.25 m planks along u, grain stretched along them
        grain = cv2.resize(value_noise(rng, 5, base_cells=16), (TILE, TILE))
        grain = np.roll(cv2.blur(grain, (31, 1)), 7, axis=1)
        plank = rng.random(32).astype(np.float32)[(np.arange(TILE) // 8)][:, None]
        tex = _lerp(c0, c1, 0.5 * grain + 0.3 * plank + 0.2 * n)
        tex[(np.arange(TILE) % 8) == 0] *= 0.6
    elif kind == "poster":  # colourful blobs: three independent noise channels
        chans = [value_noise(rng, 4, base_cells=3) for _ in range(3)]
        tex = np.stack(chans, -1) * 0.8 + 0.1
    else:
        raise ValueError(f"unknown texture kind {kind!r}")
    return np.clip(tex, 0, 1).astype(np.float32)


def build_atlas(tiles: list[np.ndarray]) -> Atlas:
    """Packs the mip pyramids of `tiles` (each `(TILE, TILE, 3)`) into one `Atlas`."""
    chunks, base, off = [], np.zeros((len(tiles), LEVELS), np.int64), 0
    for m, tile in enumerate(tiles):
        level = tile
        for lvl in range(LEVELS):
            base[m, lvl] = off
            chunks.append(level.reshape(-1, 3))
            off += level.shape[0] * level.shape[1]
            if lvl + 1 < LEVELS:  # a 2x2 box filter keeps the tile periodic
                level = cv2.resize(level, (level.shape[1] // 2, level.shape[0] // 2), interpolation=cv2.INTER_AREA)
    return Atlas(np.concatenate(chunks).astype(np.float32), base)


def _bilinear(atlas: Atlas, mat: np.ndarray, u: np.ndarray, v: np.ndarray, lvl: np.ndarray) -> np.ndarray:
    """Bilinear, wrapping sample of level `lvl` (int per pixel) at level-0 texel coords (u, v)."""
    size = (TILE >> lvl).astype(np.int64)
    scale = np.ldexp(np.float32(1.0), -lvl)
    x, y = u * scale - 0.5, v * scale - 0.5  # texel centres at integer + 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    mask = size - 1
    xi, yi = x0.astype(np.int64), y0.astype(np.int64)
    x0i, x1i, y0i, y1i = xi & mask, (xi + 1) & mask, yi & mask, (yi + 1) & mask
    b = atlas.base[mat, lvl]
    t = atlas.texels
    top = t[b + y0i * size + x0i] * (1 - fx) + t[b + y0i * size + x1i] * fx
    bot = t[b + y1i * size + x0i] * (1 - fx) + t[b + y1i * size + x1i] * fx
    return top * (1 - fy) + bot * fy


def sample(atlas: Atlas, mat: np.ndarray, u: np.ndarray, v: np.ndarray, lod: np.ndarray) -> np.ndarray:
    """Trilinear texture lookup.

    Args:
        atlas: packed textures.
        mat: `(P,)` int material index per sample.
        u, v: `(P,)` float level-0 texel coordinates (world metres times `TEXELS_PER_M`).
        lod: `(P,)` float mip level (log2 of the pixel footprint in texels).

    Returns:
        `(P, 3)` float32 albedo.
    """
    lod = np.clip(lod, 0, LEVELS - 1.001).astype(np.float32)
    l0 = np.floor(lod).astype(np.int64)
    w = (lod - l0)[:, None]
    return _bilinear(atlas, mat, u, v, l0) * (1 - w) + _bilinear(atlas, mat, u, v, l0 + 1) * w
