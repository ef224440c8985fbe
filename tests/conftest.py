"""Suite-wide settings.

- Tests compile from scratch (no persistent XLA cache shared between pytest-xdist workers or
  left behind in ~/.cache).
- XLA:CPU's backend (LLVM) optimisation is off: the suite is bound by compile time (the exact
  meta step of a 2-channel network compiles for minutes at the default level, about 2x faster
  at level 0), not by running the tiny programs it compiles. The numerics are the same
  operations; only the generated code's speed differs. Set JAXVO_TEST_XLA_OPT=default to test
  with the flags a user gets.
"""

import os

os.environ.setdefault("JAXVO_XLA_CACHE", "off")
if os.environ.get("JAXVO_TEST_XLA_OPT", "0") != "default":
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_backend_optimization_level=0").strip()
