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
      /usr/bin/time -o id.time -f "%M %e" $fdi identify rec.csv --inputs u1,u2 --outputs a1,a4 \
        --order 160 --out m.json -v > id.log 2>&1
      read -r kb secs < id.time
      l=$(sed -n 's/.*(the first \([0-9]*\) samples.*/\1/p' id.log | head -n 1)
      hankel=$(sed -n 's/^ERA: Hankel \([0-9]* x [0-9]*\) blocks.*/\1/p' id.log | head -n 1)
      echo "| fdi identify (l = $l, $hankel Hankel, n = 160) | $((n * 1000 + 1)) | $size | $((kb / 1024)) MB | ${secs} s |"
    fi
    rm -f rec.csv res.csv
  done
  cat <<'TEXT'

`fdi monitor` on CSV streams: one thread parses rows in blocks of 1024, at most eight blocks
wait for the other, which filters and writes; its memory is those blocks, the detector's
history (`2 (p + 1)` samples per channel) and I/O buffers, independent of the record's length.
With `--plot`, `--truth` or a MAT file it holds the record and its residuals in memory.

`fdi identify` holds the records' channels (`8 (r + q)` bytes per sample: 32 MB for the
1 M-sample, two-input, two-output record above) and, instead of the `N x (r + l (r + q))`
data matrix (32 GB here), the Cholesky factor of the regressors' Gram matrix, computed from
the Gram matrix's displacement generator (its first block row and the samples entering and
leaving the summation window: `O(l (r + q)^2)` numbers) without the Gram matrix itself: one
buffer of `8 m^2` bytes for `m = r + l (r + q)` unknowns, of which the lower half is
written (64 MB resident at `l = 1000` with two inputs and two outputs). Before 2026-12-24
the Gram matrix of `(l + 1)(r + q)` lagged channels was summed and factored in its own
buffer (the whole job at the defaults on a 50,000-sample record: 202 MB with two outputs,
228 MB with four; three such matrices before that, 398 and 613 MB; then 196 and 172-188 MB;
since ERA keeps its eigenvectors by inverse iteration, without the tridiagonal matrix's
`n x n` eigenvector matrix, 135 MB with two outputs, 179 MB with four).
Where the factor fails or the Gram matrix is too ill-conditioned for it, the Gram matrix is
summed for the spectral solve (one matrix of about `8 ((l + 1)(r + q))^2` bytes). The Gram matrix's first block row is summed by FFT, in blocks of
at most 262,144 samples for a longer record: `2 (r + q)` spectra of at most that many points
(16 bytes a point: 34 MB for two inputs and two outputs; until 2026-12-24 the whole record's,
134 MB for the 1 M-sample record above, 2.1 GB for 10 M samples). ERA adds the
Hankel matrix and its SVD (`alpha q x beta r`). The orthogonal fallback (only for
near-singular Gram matrices, e.g. noise-free data) reduces the data matrix block by block,
keeping at most about three times the Gram matrix.
TEXT
} > "$OLDPWD/docs/memory.md"
cat "$OLDPWD/docs/memory.md"
