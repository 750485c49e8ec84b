#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 600), as many at once as there are cores, from
# the seed corpus (made first when absent). Crashes land in artifacts/<target>/; each target's
# log is in logs/<target>.log. Needs nightly and cargo-fuzz (cargo install cargo-fuzz).
set -euo pipefail
cd "$(dirname "$0")"
seconds=${1:-600}
targets=$(cargo +nightly fuzz list)
cargo +nightly fuzz build -O
if [ ! -d corpus ]; then
    cargo +nightly run --release --example seed_corpus -- corpus
fi
mkdir -p logs
printf '%s\n' $targets | xargs -P "$(nproc)" -I{} sh -c \
    'cargo +nightly fuzz run -O {} corpus/{} -- -max_total_time='"$seconds"' -rss_limit_mb=4096 -timeout=20 > logs/{}.log 2>&1 && echo "{}: no crash" || echo "{}: CRASH, see logs/{}.log"'
for t in $targets; do
    grep -h "^Done\|^#[0-9]*.*DONE" "logs/$t.log" | tail -1 | sed "s/^/$t: /"
done
