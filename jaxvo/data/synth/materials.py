"""Material sets: the palettes that make the visual domains (sunny town, photo town, virtual, room).

A material set maps role names (`road`, `building`, `poster`...) to lists of texture specs
`(kind, colour0, colour1, octaves)`. Scene generators pick materials by role; the atlas is built
from the flattened list, so geometry and appearance stay independent: the same town layout can
be rendered with the `town` or the `photo` set.
"""

from __future__ import annotations

import numpy as np

from jaxvo.data.synth import textures

# role -> [(kind, c0, c1, octaves)]
_TOWN = {
    "road": [("speckle", (0.22, 0.22, 0.23), (0.42, 0.41, 0.40), 6)],
    "verge": [("noise", (0.20, 0.30, 0.12), (0.45, 0.50, 0.25), 6)],
    "sidewalk": [("paving", (0.55, 0.54, 0.52), (0.72, 0.70, 0.66), 6)],
    "building": [
        ("brick", (0.45, 0.20, 0.14), (0.70, 0.38, 0.26), 6),
        ("brick", (0.55, 0.45, 0.35), (0.75, 0.65, 0.50), 6),
        ("facade", (0.55, 0.55, 0.52), (0.80, 0.78, 0.72), 6),
        ("facade", (0.65, 0.55, 0.40), (0.85, 0.75, 0.58), 6),
        ("facade", (0.40, 0.45, 0.50), (0.62, 0.66, 0.70), 6),
        ("noise", (0.50, 0.48, 0.45), (0.80, 0.78, 0.74), 6),
    ],
    "car": [
        ("noise", (0.55, 0.08, 0.06), (0.75, 0.15, 0.12), 3),
        ("noise", (0.10, 0.18, 0.45), (0.20, 0.30, 0.65), 3),
        ("noise", (0.75, 0.75, 0.72), (0.92, 0.92, 0.90), 3),
        ("noise", (0.08, 0.08, 0.09), (0.22, 0.22, 0.24), 3),
    ],
    "pole": [("noise", (0.30, 0.30, 0.30), (0.50, 0.50, 0.50), 4)],
}

# The "real" target: richer, more varied, browner palettes with more octaves of detail.
_PHOTO = {
    "road": [("speckle", (0.18, 0.17, 0.16), (0.50, 0.47, 0.44), 8)],
    "verge": [("speckle", (0.25, 0.27, 0.12), (0.55, 0.50, 0.30), 8)],
    "sidewalk": [("paving", (0.48, 0.46, 0.43), (0.78, 0.74, 0.68), 8)],
    "building": [
        ("brick", (0.35, 0.16, 0.12), (0.66, 0.42, 0.30), 8),
        ("brick", (0.40, 0.38, 0.35), (0.70, 0.62, 0.52), 8),
        ("facade", (0.45, 0.42, 0.38), (0.85, 0.80, 0.70), 8),
        ("facade", (0.58, 0.50, 0.42), (0.90, 0.82, 0.66), 8),
        ("speckle", (0.35, 0.34, 0.32), (0.75, 0.72, 0.66), 8),
        ("facade", (0.32, 0.34, 0.30), (0.60, 0.60, 0.52), 8),
    ],
    "car": [
        ("speckle", (0.35, 0.10, 0.08), (0.70, 0.30, 0.25), 5),
        ("speckle", (0.12, 0.16, 0.30), (0.40, 0.45, 0.60), 5),
        ("speckle", (0.55, 0.55, 0.52), (0.90, 0.88, 0.84), 5),
    ],
    "pole": [("speckle", (0.25, 0.24, 0.22), (0.55, 0.52, 0.48), 6)],
}

# The "Carla" source: flat, saturated, low detail.
_VIRTUAL = {
    "road": [("flat", (0.30, 0.30, 0.34), (0.40, 0.40, 0.44), 2)],
    "verge": [("flat", (0.10, 0.65, 0.15), (0.20, 0.80, 0.25), 1)],
    "sidewalk": [("paving", (0.75, 0.72, 0.60), (0.80, 0.78, 0.66), 1)],
    "building": [
        ("flat", (0.85, 0.20, 0.15), (0.95, 0.35, 0.25), 2),
        ("flat", (0.15, 0.35, 0.85), (0.30, 0.50, 0.95), 2),
        ("flat", (0.95, 0.80, 0.15), (1.00, 0.90, 0.35), 2),
        ("facade", (0.85, 0.85, 0.88), (0.92, 0.92, 0.95), 1),
        ("flat", (0.60, 0.20, 0.75), (0.75, 0.35, 0.90), 2),
    ],
    "car": [("flat", (0.95, 0.05, 0.05), (1.0, 0.2, 0.2), 1), ("flat", (0.05, 0.85, 0.85), (0.2, 1.0, 1.0), 1)],
    "pole": [("flat", (0.9, 0.9, 0.9), (1.0, 1.0, 1.0), 1)],
}

_ROOM = {
    "floor": [("planks", (0.45, 0.30, 0.18), (0.70, 0.50, 0.32), 6), ("speckle", (0.30, 0.32, 0.38), (0.50, 0.52, 0.60), 6)],
    "wall": [
        ("noise", (0.78, 0.76, 0.70), (0.90, 0.88, 0.82), 6),
        ("brick", (0.60, 0.35, 0.28), (0.80, 0.55, 0.45), 6),
        ("noise", (0.70, 0.78, 0.72), (0.85, 0.90, 0.84), 6),
    ],
    "ceiling": [("noise", (0.85, 0.85, 0.84), (0.95, 0.95, 0.94), 4)],
    "wood": [("planks", (0.40, 0.25, 0.12), (0.62, 0.44, 0.26), 6), ("planks", (0.65, 0.55, 0.40), (0.85, 0.75, 0.58), 6)],
    "dark": [("noise", (0.05, 0.05, 0.06), (0.18, 0.18, 0.20), 4)],
    "poster": [("poster", (0, 0, 0), (1, 1, 1), 4) for _ in range(5)],
    "clutter": [
        ("noise", (0.70, 0.15, 0.10), (0.90, 0.35, 0.25), 5),
        ("noise", (0.15, 0.45, 0.20), (0.35, 0.65, 0.40), 5),
        ("noise", (0.20, 0.30, 0.70), (0.40, 0.50, 0.90), 5),
        ("speckle", (0.80, 0.75, 0.60), (0.95, 0.92, 0.85), 5),
    ],
}

SETS = {"town": _TOWN, "photo": _PHOTO, "virtual": _VIRTUAL, "room": _ROOM}


def roles(set_name: str) -> dict[str, list[int]]:
    """Material indices per role for a material set (indices into the flattened list)."""
    out, i = {}, 0
    for role, specs in SETS[set_name].items():
        out[role] = list(range(i, i + len(specs)))
        i += len(specs)
    return out


def build(set_name: str, seed: int) -> textures.Atlas:
    """Renders every texture of a material set into an atlas (deterministic in `seed`)."""
    rng = np.random.default_rng([seed, 7])
    specs = [s for group in SETS[set_name].values() for s in group]
    return textures.build_atlas([textures.make_texture(k, c0, c1, rng, o) for k, c0, c1, o in specs])
