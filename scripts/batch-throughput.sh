#!/usr/bin/env bash
# Throughput of `rfslam batch` on 16 generated buildings (3 walkers, 10 min each) with --jobs 1 and
# --jobs 2 (radio maps not written), and each batch's peak memory, as docs/BATCH.md reports them. Usage:
#   bash scripts/batch-throughput.sh [WORK_DIR]     (default: target/batch-throughput)
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-target/batch-throughput}
cargo build --release -q
rfslam=./target/release/rfslam
mkdir -p "$work"
list="$work/buildings.list"
if [ ! -f "$list" ]; then
  : >"$list.tmp"
  for k in $(seq 0 15); do
    d="$work/data/building$k"
    rm -rf "$d"
    "$rfslam" simulate --seed $((100 + k)) --users 3 --duration 600 --out "$d" >/dev/null
    printf 'building%s\tdata/building%s\n' "$k" "$k" >>"$list.tmp"
  done
  mv "$list.tmp" "$list"
fi
printf '| --jobs | datasets | seconds | datasets/min | peak memory |\n|---|---|---|---|---|\n'
for jobs in 1 2; do
  out="$work/out-jobs$jobs"
  rm -rf "$out"
  line=$("$rfslam" batch --list "$list" --out "$out" --jobs "$jobs" --radio-map none 2>&1 >/dev/null |
    grep 'rfslam: batch:')
  secs=$(sed -E 's/.* in ([0-9.]+) s .*/\1/' <<<"$line")
  mem=$(sed -E 's/.*peak memory (.*)$/\1/' <<<"$line")
  printf '| %s | 16 | %s | %.1f | %s |\n' "$jobs" "$secs" "$(awk -v s="$secs" 'BEGIN { print 16 * 60 / s }')" "$mem"
done
