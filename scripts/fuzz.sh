#!/usr/bin/env bash
# Fuzzes the three file readers with cargo-fuzz (libFuzzer), SECONDS_EACH seconds each
# (default 600), starting from the committed seeds in fuzz/seeds/. Needs `cargo install
# cargo-fuzz`; runs on a stable toolchain without sanitizers (RUSTC_BOOTSTRAP lets
# cargo-fuzz pass its flags), which still catches panics, aborts and timeouts.
#
#   scripts/fuzz.sh [SECONDS_EACH]
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
secs=${1:-600}
for target in csv_reader model_file detector_file; do
  mkdir -p "corpus/$target"
  echo "== $target, $secs s"
  RUSTC_BOOTSTRAP=1 cargo fuzz run -s none "$target" "corpus/$target" "seeds/$target" -- \
    -max_total_time="$secs" -max_len=65536 -timeout=10 2>&1 | grep -E "^(#[0-9]+.*(DONE|pulse)|Done|==|SUMMARY|.*panicked|.*crash)" | tail -n 4
done
