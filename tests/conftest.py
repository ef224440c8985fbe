"""Suite-wide settings.

- Tests compile from scratch (no persistent XLA cache shared between pytest-xdist workers or
  left behind in ~/.cache).
- XLA:CPU's backend (LLVM) optimisation is off: the suite is bound by compile time (hundreds of
  programs, each run a few times on 16x32 images), and level 0 compiles 1.2-2.4x faster while
  running steps several times slower, a loss for users but a gain here (benchmarks/RESULTS.md).
  The numerics are the same operations; only the generated code's speed differs. Set
  JAXVO_TEST_XLA_OPT=default to test with the flags a user gets.
"""

import os

os.environ.setdefault("JAXVO_XLA_CACHE", "off")
if os.environ.get("JAXVO_TEST_XLA_OPT", "0") != "default":
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_backend_optimization_level=0").strip()
