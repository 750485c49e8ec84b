#!/usr/bin/env bash
# Times the original PyTorch H2O-CA and ours side by side on this machine, same shapes and
# thread count, and prints both columns with their ratios (PyTorch's time over ours: above 1
# means we are faster). The two take turns, ROUNDS times (so that a busy minute on a shared
# machine falls on both), and each figure is the median over the rounds of each run's median.
# Not part of CI: it installs PyTorch (CPU) into target/bench-venv.
#
#   bash bench/compare-pytorch.sh [THREADS] [ROUNDS]
set -euo pipefail
cd "$(dirname "$0")/.."
threads="${1:-$(nproc)}"
rounds="${2:-3}"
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
for round in $(seq "$rounds"); do
    echo "round $round of $rounds" >&2
    "$venv/bin/python" bench/pytorch_h2oca.py --threads "$threads" > "$out/pytorch-$round.json"
    target/release/h2oca bench --json --threads "$threads" > "$out/h2oca-$round.json"
done
"$venv/bin/python" - "$out" "$rounds" <<'PY'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
def merged(name):
    runs = [json.load(open(f"{out}/{name}-{r}.json")) for r in range(1, rounds + 1)]
    return {k: statistics.median(r[k] for r in runs) if isinstance(v, (int, float)) else v
            for k, v in runs[0].items()}
torch, ours = merged("pytorch"), merged("h2oca")
print(f"{torch['backend']} against {ours['backend']}, {ours['threads']} threads "
      f"(medians of {rounds} alternating rounds)")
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
