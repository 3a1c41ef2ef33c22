#!/usr/bin/env bash
# Sets up a virtual environment with mdof 0.0.23, runs it and fdi on the painter-street
# earthquake records at equal settings (scripts/compare_real.py) and writes its section of
# docs/performance.md. Run it on an otherwise idle machine: every tool is timed by wall
# clock. The records are read from ../shared/data/painter-street (all six) when it exists,
# from fixtures/painter-street otherwise, or from the directory given.
#
#   scripts/compare-real.sh [DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
data=${1:-../shared/data/painter-street}
[ -d "$data" ] || data=fixtures/painter-street
cargo build --release -q -p fdi-cli
venv=target/compare-venv
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q numpy scipy mdof==0.0.23
out=$(mktemp)
trap 'rm -f "$out"' EXIT
"$venv/bin/python" scripts/compare_real.py "$PWD/target/release/fdi" "$data" > "$out"
python3 scripts/splice.py docs/performance.md compare-real < "$out"
cat "$out"
