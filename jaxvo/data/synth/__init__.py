"""The embedded synthetic world: a seeded NumPy ray caster that writes KITTI and TUM layouts.

Public API:
    `PRESETS`, `get_preset(name)`: the named domains (presets.py).
    `make_plan(preset, seq, frames=, size=, seed=)`, `render_frame(plan, i)`: in-memory rendering.
    `write_sequence(preset, out, seq, ...)`: render one sequence to disk (all cores, atomic).
    `ensure_dataset(preset, seqs=, frames=, size=, seed=, root=)`: render once into the cache.
    `open_synth(preset, seq, ...)`: ensure, then open as a `jaxvo.data.Sequence`.
"""

from jaxvo.data.synth.cache import cache_root, dataset_key, ensure_dataset, open_synth
from jaxvo.data.synth.generate import sequence_dir, write_sequence
from jaxvo.data.synth.presets import PRESETS, Preset
from jaxvo.data.synth.presets import get as get_preset
from jaxvo.data.synth.render import VERSION, Plan, make_plan, render_frame

__all__ = [
    "PRESETS", "Plan", "Preset", "VERSION", "cache_root", "dataset_key", "ensure_dataset", "get_preset",
    "make_plan", "open_synth", "render_frame", "sequence_dir", "write_sequence",
]
