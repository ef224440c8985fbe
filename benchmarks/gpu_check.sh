#!/usr/bin/env bash
# One GPU check, within 10 minutes (issue 14): parity and finite-difference tests on the device,
# forward / train / first-order / exact meta steps at the `paper` config, and `jaxvo adapt` fps
# per mode, into one JSON-lines file. Without a GPU it says so and exits 0.
#
#   pip install -e ".[cuda,test]" && bash benchmarks/gpu_check.sh [OUT.jsonl]
#   GPU_CHECK_MEMORY=1 bash benchmarks/gpu_check.sh     # also the memory plan with remat (+10 min)
set -uo pipefail
cd "$(dirname "$0")/.."
out="${1:-benchmarks/results/gpu_check.jsonl}"
if ! python -c "import jax, sys; sys.exit(0 if any(d.platform == 'gpu' for d in jax.devices()) else 1)" 2>/dev/null; then
  echo "gpu_check: no GPU visible to JAX ($(python -c 'import jax; print(jax.devices())' 2>/dev/null || echo 'jax not importable')); nothing to do"
  exit 0
fi
mkdir -p "$(dirname "$out")"
python -c "import jax, json, platform; print(json.dumps({'bench': 'gpu_check', 'device': str(jax.devices()[0]), 'jax': jax.__version__, 'host': platform.node()}))" | tee -a "$out"
# 1. Parity and finite differences on the device (float64 cases enable x64 themselves).
timeout 240 python -m pytest -q -p no:xdist tests/meta tests/geometry tests/losses tests/adapt/test_order.py \
  2>&1 | tail -3 | python -c "import json, sys; print(json.dumps({'bench': 'gpu_tests', 'tail': sys.stdin.read()}))" | tee -a "$out"
# 2. Steps at the paper's config (128x416, N = 9, batch 4).
timeout 240 python benchmarks/meta_grad.py --config paper --batch 4 --runs 5 --out "$out"
# 3. Online adaptation fps per mode at 128x416, N = 9.
timeout 120 python benchmarks/online_fps.py --config paper --windows 9 --sizes 128x416 --frames 60 --out "$out"
# 4. Optional, beyond the 10 minutes (GPU_CHECK_MEMORY=1): XLA:GPU's memory plan of the
#    meta steps with and without encoder remat (benchmarks/RESULTS.md: no effect on XLA:CPU).
if [ "${GPU_CHECK_MEMORY:-0}" = "1" ]; then
  timeout 600 python benchmarks/memory_estimate.py --config paper --batch 4 --steps meta_first_order,meta_exact \
    --remat none,encoders --out "$out"
fi
echo "gpu_check: wrote $out"
