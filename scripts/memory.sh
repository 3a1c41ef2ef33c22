#!/usr/bin/env bash
# Peak memory of `fdi monitor` on 1 M- and 10 M-sample truss records (it streams, so the peak
# should not grow with the length), and of `fdi identify` on a 1 M-sample record (bounded by
# the Gram matrix, not the data matrix). Writes docs/memory.md. Needs ~1.5 GB of disk.
#
#   scripts/memory.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p fdi-cli
fdi=$PWD/target/release/fdi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
peak() { /usr/bin/time -f "%M %e" "$@" 2>&1 >/dev/null | tail -n 1; }
$fdi simulate truss --seconds 1 --out tiny.csv --model-out exact.json 2>/dev/null
$fdi synthesize exact.json --out det.json > /dev/null 2>&1
{
  echo "# Peak memory"
  echo
  echo "Measured by \`scripts/memory.sh\` with GNU time (maximum resident set size) on $(nproc) cores."
  echo
  echo "| command | samples | file size | peak RSS | wall time |"
  echo "|---|---|---|---|---|"
  for n in 1000 10000; do
    $fdi simulate truss --faulty --seconds $n --out rec.csv 2>/dev/null
    size=$(du -h rec.csv | cut -f1)
    read -r kb secs < <(peak $fdi monitor det.json rec.csv --out res.csv)
    echo "| fdi monitor (exact truss model, 4 sensors) | $((n * 1000 + 1)) | $size | $((kb / 1024)) MB | ${secs} s |"
    if [ "$n" = 1000 ]; then
      read -r kb secs < <(peak $fdi identify rec.csv --inputs u1,u2 --outputs a1,a4 --order 160 --out m.json)
      echo "| fdi identify (l = 1000, 500 x 500 Hankel, n = 160) | $((n * 1000 + 1)) | $size | $((kb / 1024)) MB | ${secs} s |"
    fi
    rm -f rec.csv res.csv
  done
} > "$OLDPWD/docs/memory.md"
cat "$OLDPWD/docs/memory.md"
