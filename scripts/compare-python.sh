#!/usr/bin/env bash
# Sets up a virtual environment with mdof 0.0.23 and python-control 0.10 from the package
# index, runs them and fdi on the same records (scripts/compare_python.py: a random
# 160-state system and the truss test bed), and writes its section of docs/performance.md.
# Run it on an otherwise idle machine: every tool is timed by wall clock.
#
#   scripts/compare-python.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p fdi-cli
venv=target/compare-venv
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q numpy scipy mdof==0.0.23 control==0.10.1
out=$(mktemp)
trap 'rm -f "$out"' EXIT
"$venv/bin/python" scripts/compare_python.py "$PWD/target/release/fdi" > "$out"
python3 scripts/splice.py docs/performance.md compare-python < "$out"
cat "$out"
