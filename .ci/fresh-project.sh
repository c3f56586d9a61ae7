#!/usr/bin/env bash
# A project outside the workspace that depends on the backend by path, and on nothing else of rfslam,
# builds and solves M3500 to its reference optimum (skipped plainly without ../shared).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
graph="$root/../shared/data/posegraph/M3500.g2o"
if [ ! -f "$graph" ]; then
  echo "SKIPPED fresh-project: $graph is not present"
  exit 0
fi
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
mkdir -p "$dir/src"
cat >"$dir/Cargo.toml" <<TOML
[package]
name = "uses-rfslam-graph"
version = "0.1.0"
edition = "2021"

[dependencies]
rfslam-graph = { path = "$root" }
TOML
cp "$root/examples/solve_g2o.rs" "$dir/src/main.rs"
# The workspace's lock file pins the same versions; its target folder holds them built.
cp "$root/Cargo.lock" "$dir/Cargo.lock"
CARGO_TARGET_DIR="$root/target" cargo run --release --quiet --manifest-path "$dir/Cargo.toml" -- "$graph" rust \
  | tee "$dir/out.txt" | grep -E "Final chi2|Termination"
# M3500's reference chi2 is 137.913 (../shared/data/README.md).
awk '/Final chi2/ { v = $3 + 0; ok = (v > 137.912 && v < 137.914) } END { if (!ok) { print "fresh-project: wrong chi2"; exit 1 } }' "$dir/out.txt"
