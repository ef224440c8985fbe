"""Suite-wide settings: tests compile from scratch (no persistent XLA cache shared between
pytest-xdist workers or left behind in ~/.cache)."""

import os

os.environ.setdefault("JAXVO_XLA_CACHE", "off")
