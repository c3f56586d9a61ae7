#!/usr/bin/env bash
# The floor plan's defaults by leave-one-floor-out and leave-one-building-out (docs/FLOOR_PLAN.md):
# runs the eight shared floors anchored with the plan over a grid of `[floor_plan] prior_sigma` by
# `tolerance`, then picks a setting on the training floors (by mean RMSE below the raw PDR, alone and
# with the estimate's mean share in the walkable area at least 95 %) and scores it on the held-out ones.
# Then the same folds over how the plan enters the graph (`method`, `distance_sigma`), picking on the
# training floors the setting that keeps at least 95 % of every floor's estimate in the walkable area
# (the issue's bound), best by mean RMSE below the raw PDR. Last, the same folds over
# `dead_reckoning` (match a walk's own dead reckoning too, and keep the match that crosses fewer walls).
# Usage:  bash scripts/floor-plan-folds.sh [WORK_DIR]     (default: target/floor-plan-folds)
set -euo pipefail
source "$(dirname "$0")/floors.sh"
floors_setup target/floor-plan-folds "${1:-}"
for p in 0.1 0.3 1.0; do
  for t in 0.5 0.75 1.0; do
    c="$work/c_${p}_${t}.toml"
    printf '[floor_plan]\npath = "auto"\nprior_sigma = %s\ntolerance = %s\n' "$p" "$t" >"$c"
    [ -f "$work/out_${p}_${t}/summary.csv" ] || ./target/release/rfslam batch --backend rust --radio-map none \
      --config "$c" --out "$work/out_${p}_${t}" --jobs 2 "$floors"/*/* >"$work/log_${p}_${t}.txt" 2>&1
  done
done
methods="match:- both:0.003 both:0.01 both:0.03 both:0.1 both:1.0 distance:0.3 distance:1.0"
for m in $methods; do
  name=${m%%:*}; sigma=${m##*:}; c="$work/m_${name}_${sigma}.toml"
  printf '[floor_plan]\npath = "auto"\nmethod = "%s"\n' "$name" >"$c"
  [ "$sigma" = - ] || printf 'distance_sigma = %s\n' "$sigma" >>"$c"
  [ -f "$work/mout_${name}_${sigma}/summary.csv" ] || ./target/release/rfslam batch --backend rust --radio-map none \
    --config "$c" --out "$work/mout_${name}_${sigma}" --jobs 2 "$floors"/*/* >"$work/mlog_${name}_${sigma}.txt" 2>&1
done
for dr in true false; do
  c="$work/d_${dr}.toml"
  printf '[floor_plan]\npath = "auto"\ndead_reckoning = %s\n' "$dr" >"$c"
  [ -f "$work/dout_${dr}_/summary.csv" ] || ./target/release/rfslam batch --backend rust --radio-map none \
    --config "$c" --out "$work/dout_${dr}_" --jobs 2 "$floors"/*/* >"$work/dlog_${dr}.txt" 2>&1
done
python3 - "$work" $methods <<'PY'
import csv, json, statistics as st, sys
work = sys.argv[1]
methods = [tuple(m.split(":")) for m in sys.argv[2:]]
grid = [(p, t) for p in ("0.1", "0.3", "1.0") for t in ("0.5", "0.75", "1.0")]
site1, site2 = ["B1", "site1_F2", "F4"], ["F1", "site2_F2", "F3", "F5", "F7"]
floors = site1 + site2
def score(c, floor, out="out"):
    rows = csv.DictReader(open(f"{work}/{out}_{c[0]}_{c[1]}/summary.csv"))
    row = next(r for r in rows if r["dataset"] == floor)
    report = json.load(open(f"{work}/{out}_{c[0]}_{c[1]}/{floor}/report.json"))
    inside = report["floor_plan"]["estimate_inside"]
    return 1 - float(row["estimate_rmse"]) / float(row["raw_rmse"]), inside
s = {c: {f: score(c, f) for f in floors} for c in grid}
def pick(train, bound):
    ok = [c for c in grid if bound is None or st.mean(s[c][f][1] for f in train) >= bound]
    return max(ok, key=lambda c: st.mean(s[c][f][0] for f in train))
default = ("1.0", "1.0")
for bound, what in ((None, "by RMSE alone"), (0.95, "with the mean inside >= 95 %")):
    print(f"{what}:")
    for name, train, test in (("site1 -> site2", site1, site2), ("site2 -> site1", site2, site1)):
        c = pick(train, bound)
        held = 100 * st.mean(s[c][f][0] for f in test)
        dflt = 100 * st.mean(s[default][f][0] for f in test)
        inside = [100 * s[c][f][1] for f in test]
        print(f"  {name}: prior {c[0]} m, tolerance {c[1]} m; held out {held:.1f} % below raw "
              f"(defaults {dflt:.1f} %), {min(inside):.1f}-{max(inside):.1f} % inside")
    lofo = [(f, pick([g for g in floors if g != f], bound)) for f in floors]
    held = 100 * st.mean(s[c][f][0] for f, c in lofo)
    print(f"  leave-one-floor-out: picks {sorted(set(c for _, c in lofo))}, held out {held:.1f} %")
print("how the plan enters the graph (every training floor >= 95 % inside, then best RMSE):")
m = {c: {f: score(c, f, "mout") for f in floors} for c in methods}
def pick_m(train):
    ok = [c for c in methods if all(m[c][f][1] >= 0.95 for f in train)] or methods
    return max(ok, key=lambda c: st.mean(m[c][f][0] for f in train))
for c in methods:
    gain = 100 * st.mean(m[c][f][0] for f in floors)
    inside = [100 * m[c][f][1] for f in floors]
    print(f"  {c[0]} {c[1]}: {gain:.1f} % below raw, {min(inside):.1f}-{max(inside):.1f} % inside")
for name, train, test in (("site1 -> site2", site1, site2), ("site2 -> site1", site2, site1)):
    c = pick_m(train)
    held = 100 * st.mean(m[c][f][0] for f in test)
    inside = [100 * m[c][f][1] for f in test]
    print(f"  {name}: {c[0]} {c[1]}; held out {held:.1f} % below raw, {min(inside):.1f}-{max(inside):.1f} % inside")
lofo = [(f, pick_m([g for g in floors if g != f])) for f in floors]
held = 100 * st.mean(m[c][f][0] for f, c in lofo)
inside = [100 * m[c][f][1] for f, c in lofo]
print(f"  leave-one-floor-out: picks {[(f, c) for f, c in lofo]}, held out {held:.1f} %, "
      f"{min(inside):.1f}-{max(inside):.1f} % inside")
print("the dead reckoning matched too (by mean RMSE below the raw PDR):")
d = {c: {f: score(c, f, "dout") for f in floors} for c in (("true", ""), ("false", ""))}
for c in d:
    gain = [100 * d[c][f][0] for f in floors]
    print(f"  dead_reckoning = {c[0]}: {st.mean(gain):.1f} % below raw, per floor "
          + ", ".join(f"{f} {g:.1f}" for f, g in zip(floors, gain)))
def pick_d(train):
    return max(d, key=lambda c: st.mean(d[c][f][0] for f in train))
for name, train, test in (("site1 -> site2", site1, site2), ("site2 -> site1", site2, site1)):
    c = pick_d(train)
    print(f"  {name}: {c[0]}; held out {100 * st.mean(d[c][f][0] for f in test):.1f} % below raw")
lofo = [(f, pick_d([g for g in floors if g != f])[0]) for f in floors]
held = 100 * st.mean(d[(c, "")][f][0] for f, c in lofo)
print(f"  leave-one-floor-out: picks {[(f, c) for f, c in lofo]}, held out {held:.1f} %")
PY
