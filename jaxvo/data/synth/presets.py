"""Named presets: a geometry, a camera path, a material set and an appearance schedule.

Presets that share a `geometry` share their layouts and paths for the same (seed, sequence):
`town_fog` sequence 09 is `town_sunny` sequence 09 in fog, so domain effects can be isolated.
See docs/data.md for the table of presets and the experiments they reproduce in miniature.
"""

from __future__ import annotations

import dataclasses

from jaxvo.data.synth.shade import Appearance

SUNNY = Appearance()
FOG = Appearance(
    sun=0.15, ambient=0.8, fog_density=1 / 30, fog_colour=(0.72, 0.73, 0.75), saturation=0.6,
    sky_zenith=(0.70, 0.72, 0.75), sky_horizon=(0.75, 0.76, 0.78), noise=2 / 255,
)
DUSK = Appearance(
    sun_elevation=8.0, sun_azimuth=200.0, sun=0.9, ambient=0.35, tint=(1.15, 0.95, 0.8), exposure=0.6,
    sky_zenith=(0.25, 0.25, 0.45), sky_horizon=(0.95, 0.6, 0.35), noise=3 / 255, drift=0.01,
)
PHOTO = Appearance(sun_elevation=32.0, sun=0.7, ambient=0.5, vignette=0.35, contrast=1.1, noise=2 / 255, drift=0.004, tint=(1.03, 1.0, 0.96))
VIRTUAL = Appearance(sun_elevation=55.0, sun=0.9, ambient=0.35, noise=0.0, saturation=1.2, sky_zenith=(0.2, 0.45, 0.95), sky_horizon=(0.55, 0.75, 1.0))
INDOOR = Appearance(sun_elevation=60.0, sun_azimuth=60.0, sun=0.35, ambient=0.7, tint=(1.05, 1.0, 0.92), noise=2 / 255)

KITTI_K = (718.856, 718.856, 607.1928, 185.2157)  # seq 00 P2 at 1241x376
KITTI_SIZE = (376, 1241)
FR1_K = (517.3, 516.5, 318.6, 255.3)  # TUM freiburg1 at 640x480
TUM_SIZE = (480, 640)
SOURCE_SEQS = tuple(f"{i:02d}" for i in range(9))
TARGET_SEQS = ("09", "10")


@dataclasses.dataclass(frozen=True)
class Preset:
    """One synthetic domain.

    Attributes:
        name: preset name (`jaxvo synth --preset NAME`).
        description: one line, shown by `--list-presets`.
        role: the experiment role (source, target, ...).
        layout: 'kitti' or 'tum' on-disk layout.
        geometry: 'town', 'virtual', 'room' or 'fr2_desk' (same geometry + seed + seq = same layout).
        materials: material set name (see materials.py).
        appearance: appearance schedule; several entries cycle every `change_every` frames.
        change_every: frames per appearance (0: `frames // len(appearance)`).
        blend_frames: frames over which consecutive appearances cross-fade.
        size: default (H, W) in px.
        frames: default frames per sequence.
        seqs: default sequence ids.
        fps: frame rate (Hz).
        cam_height: camera height above the ground (m; driving only).
        focal_scale: focal length relative to the base camera (KITTI P2 or TUM fr1).
    """

    name: str
    description: str
    role: str
    layout: str
    geometry: str
    materials: str
    appearance: tuple[Appearance, ...]
    change_every: int = 0
    blend_frames: int = 20
    size: tuple[int, int] = (128, 416)
    frames: int = 500
    seqs: tuple[str, ...] = TARGET_SEQS
    fps: float = 10.0
    cam_height: float = 1.65
    focal_scale: float = 1.0

    @property
    def base_camera(self) -> tuple[tuple[float, ...], tuple[int, int]]:
        """(fx, fy, cx, cy) and the (H, W) they refer to, before resizing to `size`."""
        return (KITTI_K, KITTI_SIZE) if self.layout == "kitti" else (FR1_K, TUM_SIZE)


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in [
        Preset("town_sunny", "KITTI-like town, sunny: the pretraining source (00-08), in-domain test 09-10", "source", "kitti", "town", "town", (SUNNY,), seqs=SOURCE_SEQS),
        Preset("town_fog", "same towns in fog: overcast, desaturated, sigma 2/255 (unseen weather)", "target", "kitti", "town", "town", (FOG,)),
        Preset("town_dusk", "same towns at dusk: low warm sun, exposure 0.6, sigma 3/255, exposure drift (unseen light)", "target", "kitti", "town", "town", (DUSK,)),
        Preset("town_photo", "'real' target: richer textures, vignetting, noise, other focal length and camera height", "target", "kitti", "town", "photo", (PHOTO,), cam_height=1.5, focal_scale=0.92),
        Preset("virtual_flat", "'Carla' source: denser, taller city, flat saturated colours, no noise", "source", "kitti", "virtual", "virtual", (VIRTUAL,), seqs=SOURCE_SEQS),
        Preset("town_changing", "one sequence going sunny -> fog -> dusk (continuous online adaptation)", "target", "kitti", "town", "town", (SUNNY, FOG, DUSK), frames=600),
        Preset("room_handheld", "TUM-like office, synthetic 6-DoF handheld path, 30 Hz, TUM layout", "target", "tum", "room", "room", (INDOOR,), size=(240, 320), frames=900, seqs=("00", "01"), fps=30.0),
        Preset("room_fr2desk", "TUM-like office around the real fr2/desk path (00: 53 s, 01: 16 s, 02: 7 s), TUM layout", "target", "tum", "fr2_desk", "room", (INDOOR,), size=(240, 320), frames=900, seqs=("00",), fps=30.0),
    ]
}


def get(name: str) -> Preset:
    """The preset called `name`; ValueError listing the known ones otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown preset {name!r}; expected one of: {', '.join(PRESETS)}") from None


def appearance_at(preset: Preset, frame: int, frames: int) -> Appearance:
    """The appearance of `frame` out of `frames` (cross-faded at schedule changes)."""
    from jaxvo.data.synth.shade import blend

    apps = preset.appearance
    if len(apps) == 1:
        return apps[0]
    every = preset.change_every or max(1, frames // len(apps))
    k = frame // every
    cur = apps[k % len(apps)]
    if k == 0:
        return cur
    w = min(1.0, (frame - k * every + 1) / max(preset.blend_frames, 1))
    return blend(apps[(k - 1) % len(apps)], cur, w)
