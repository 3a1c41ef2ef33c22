#!/usr/bin/env bash
# Sets up a virtual environment with mdof 0.0.23 and python-control 0.10 from the package
# index, runs them and fdi on the same record (scripts/compare_python.py), and writes
# docs/performance.md.
#
#   scripts/compare-python.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p fdi-cli
venv=target/compare-venv
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install -q numpy scipy mdof==0.0.23 control==0.10.1
"$venv/bin/python" scripts/compare_python.py "$PWD/target/release/fdi" > docs/performance.md
cat docs/performance.md
