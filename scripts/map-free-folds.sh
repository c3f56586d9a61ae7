#!/usr/bin/env bash
# The map-free anchored defaults by leave-one-floor-out and leave-one-building-out (docs/RESULTS.md,
# "Do the defaults carry across buildings"): runs the eight shared floors anchored, map-free, once at
# the defaults and once per other value of each key below (one key at a time), picks each key's value on
# the training floors by mean RMSE below the raw PDR (compass as measured), runs the fold's picks
# together, and scores them on the held-out floors against the defaults.
# Usage:  bash scripts/map-free-folds.sh [WORK_DIR]     (default: target/map-free-folds)
set -euo pipefail
source "$(dirname "$0")/floors.sh"
floors_setup target/map-free-folds "${1:-}"
# key=default:other,other (section.key as in `rfslam config --print`)
grid="loops.variance_scale=0.1:0.05,0.2 loops.consensus_radius=4.0:3.0,6.0 loops.min_similarity=0.5:0.4,0.6
loops.pair_cap=1:3 refit.rotation_sigma=0.2:0.1,0.3 refit.scale_sigma=0.1:0.05,0.2 refit.damping=0.5:0.25,0.75
motion.axis_gate=0.35:0.25,0.45 motion.axis_min_strength=0.2:0.3"
# Runs the batch for a config of `section.key=value` pairs (none: the defaults), named by them.
run() {
  local name=${*:-defaults}; name=${name// /+}
  local out="$work/out_$name" c="$work/c_$name.toml"
  # One table per section (TOML has each table once).
  printf '%s\n' "$@" | sort | awk 'NF { d = index($0, "."); e = index($0, "="); t = substr($0, 1, d - 1)
    if (t != s) print "[" t "]"; s = t; print substr($0, d + 1, e - d - 1) " = " substr($0, e + 1) }' >"$c"
  [ -f "$out/summary.csv" ] || ./target/release/rfslam batch --backend rust --radio-map none \
    --config "$c" --out "$out" --jobs 2 "$floors"/*/* >"$work/log_$name.txt" 2>&1
  echo "$out"
}
run >/dev/null
for entry in $grid; do
  key=${entry%%=*}; rest=${entry#*=}
  others=${rest#*:}
  for x in ${others//,/ }; do run "$key=$x" >/dev/null; done
done
# Picks per fold, then each fold's picks run together.
picks=$(python3 - "$work" $grid <<'PY'
import csv, statistics as st, sys
work, grid = sys.argv[1], sys.argv[2:]
site1, site2 = ["B1", "site1_F2", "F4"], ["F1", "site2_F2", "F3", "F5", "F7"]
floors = site1 + site2
def gains(name):
    rows = {r["dataset"]: r for r in csv.DictReader(open(f"{work}/out_{name}/summary.csv"))}
    return {f: 1 - float(rows[f]["estimate_rmse"]) / float(rows[f]["raw_rmse"]) for f in floors}
base = gains("defaults")
folds = [("site1->site2", site1), ("site2->site1", site2)] + [(f"lofo:{f}", [g for g in floors if g != f]) for f in floors]
for fold, train in folds:
    chosen = []
    for entry in grid:
        key, rest = entry.split("=")
        dflt, others = rest.split(":")
        cands = [(dflt, base)] + [(v, gains(f"{key}={v}")) for v in others.split(",")]
        v = max(cands, key=lambda c: (st.mean(c[1][f] for f in train), c[0] == dflt))[0]
        if v != dflt:
            chosen.append(f"{key}={v}")
    print(fold + " " + (" ".join(chosen) or "-"))
PY
)
echo "$picks" >"$work/picks.txt"
while read -r fold chosen; do
  [ "$chosen" = - ] || run $chosen >/dev/null
done <"$work/picks.txt"
python3 - "$work" <<'PY'
import csv, statistics as st, sys
work = sys.argv[1]
site1, site2 = ["B1", "site1_F2", "F4"], ["F1", "site2_F2", "F3", "F5", "F7"]
floors = site1 + site2
def gains(name):
    rows = {r["dataset"]: r for r in csv.DictReader(open(f"{work}/out_{name}/summary.csv"))}
    return {f: 100 * (1 - float(rows[f]["estimate_rmse"]) / float(rows[f]["raw_rmse"])) for f in floors}
base = gains("defaults")
print("each value alone: mean % below raw on site1 / site2 / all floors (then per floor)")
import glob, os
for d in sorted(glob.glob(f"{work}/out_*")):
    name = os.path.basename(d)[4:]
    if "+" in name:
        continue
    g = gains(name)
    print(f"  {name:30s} {st.mean(g[f] for f in site1):5.1f} / {st.mean(g[f] for f in site2):5.1f} / "
          f"{st.mean(g.values()):5.1f}  " + " ".join(f"{g[f]:.1f}" for f in floors))
print("defaults: " + ", ".join(f"{f} {base[f]:.1f}" for f in floors) + f"; mean {st.mean(base.values()):.1f} % below raw")
lofo = {}
for line in open(f"{work}/picks.txt"):
    fold, chosen = line.split(maxsplit=1)
    chosen = chosen.strip()
    g = base if chosen == "-" else gains(chosen.replace(" ", "+"))
    if fold.startswith("lofo:"):
        f = fold[5:]
        lofo[f] = (g[f], chosen)
        continue
    test = site2 if fold == "site1->site2" else site1
    print(f"{fold}: picks {chosen}; held out " + ", ".join(f"{f} {g[f]:.1f} ({base[f]:.1f})" for f in test)
          + f"; mean {st.mean(g[f] for f in test):.1f} % against the defaults' {st.mean(base[f] for f in test):.1f} %")
print("leave-one-floor-out: " + "; ".join(f"{f} {v:.1f} ({base[f]:.1f}) picks {c}" for f, (v, c) in lofo.items())
      + f"; mean {st.mean(v for v, _ in lofo.values()):.1f} %")
PY
