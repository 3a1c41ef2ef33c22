#!/usr/bin/env bash
# Runs the scaling and large-problem criterion benchmarks (crates/perf) and the end-to-end
# `fdi monitor` benchmark (crates/fdi-cli), then plots the
# curves (docs/figures/scaling.png), fits their exponents, checks the large problems for
# correctness and writes the scaling section of docs/performance.md. About 20 minutes on
# 2 cores; run it on an otherwise idle machine.
#
#   scripts/scaling.sh            # benchmarks and report
#   scripts/scaling.sh --report   # report from the last benchmark results only
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${1:-}" != "--report" ]; then
  cargo bench -p fdi-perf --bench scaling --bench large
  cargo bench -p fdi-cli --bench monitor_file
fi
cargo build --release -q -p fdi-perf --bin perf-report
out=$(mktemp)
trap 'rm -f "$out"' EXIT
target/release/perf-report target/criterion docs/figures/scaling.png > "$out"
python3 scripts/splice.py docs/performance.md scaling < "$out"
cat "$out"
