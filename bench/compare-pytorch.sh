#!/usr/bin/env bash
# Times the original PyTorch H2O-CA and ours side by side on this machine, same shapes and
# thread count, and prints both columns with their ratios (PyTorch's time over ours: above 1
# means we are faster). Not part of CI: it installs PyTorch (CPU) into target/bench-venv.
#
#   bash bench/compare-pytorch.sh [THREADS]
set -euo pipefail
cd "$(dirname "$0")/.."
threads="${1:-$(nproc)}"
venv=target/bench-venv
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --index-url https://download.pytorch.org/whl/cpu torch \
        || "$venv/bin/pip" install --quiet torch
    "$venv/bin/pip" install --quiet numpy safetensors
fi
cargo build --release -p h2oca --quiet
out=target/bench-compare
mkdir -p "$out"
"$venv/bin/python" bench/pytorch_h2oca.py --threads "$threads" > "$out/pytorch.json"
target/release/h2oca bench --json --threads "$threads" > "$out/h2oca.json"
"$venv/bin/python" - "$out/pytorch.json" "$out/h2oca.json" <<'PY'
import json, sys
torch, ours = (json.load(open(p)) for p in sys.argv[1:3])
print(f"{torch['backend']} against {ours['backend']}, {ours['threads']} threads (medians)")
print(f"{'figure':<28}{'PyTorch':>12}{'h2oca':>12}{'ratio':>8}")
for key, name in [("train_b64_ms", "training step, batch 64"),
                  ("train_b256_ms", "training step, batch 256"),
                  ("infer_b1_ms", "inference, batch 1"),
                  ("infer_b1_p99_ms", "inference, batch 1, p99"),
                  ("infer_b256_ms", "inference, batch 256")]:
    print(f"{name:<28}{torch[key]:>10.2f}ms{ours[key]:>10.2f}ms{torch[key] / ours[key]:>8.2f}")
print(f"{'peak memory':<28}{torch['peak_memory_mb']:>10.0f}MB{ours['peak_memory_mb']:>10.0f}MB")
# The same nominal work per window for both (h2oca bench's count of the original network).
print(f"nominal GFLOP/s (matrix multiply on this machine: {ours['matmul_peak_gflops']:.0f})")
for key, name, windows in [("train_b64", "training, batch 64", 64),
                           ("train_b256", "training, batch 256", 256),
                           ("infer_b256", "inference, batch 256", 256)]:
    work = ours[key + "_gflops"] * ours[key + "_ms"]
    print(f"{name:<28}{work / torch[key + '_ms']:>12.1f}{ours[key + '_gflops']:>12.1f}")
PY
