#!/usr/bin/env bash
# The loops' shape (docs/LOOPS.md, "The loops' shape"): runs the eight shared floors anchored with round
# loops, then splits each kept loop's truth offset along and across its first node's heading, for loops
# between parallel passes (within 45 degrees) and crossing ones, and calibrates `loops.along_scale` and
# `across_scale` on seven floors at a time (95 % of the parallel loops inside their 95 % ellipse).
# Usage:  bash scripts/loop-shape.sh [WORK_DIR]     (default: target/loop-shape)
set -euo pipefail
source "$(dirname "$0")/floors.sh"
floors_setup target/loop-shape "${1:-}"
printf '[loops]\nalong_scale = 1.0\nacross_scale = 1.0\n' >"$work/round.toml"
[ -f "$work/out/summary.csv" ] || ./target/release/rfslam batch --backend rust --radio-map none \
  --config "$work/round.toml" --out "$work/out" --jobs 2 "$floors"/*/* >"$work/log.txt" 2>&1
python3 - "$work/out" <<'PY'
import csv, glob, math, statistics as st, sys
out = sys.argv[1]
floors = ["B1", "site1_F2", "F4", "F1", "site2_F2", "F3", "F5", "F7"]
parallel = math.cos(math.radians(45))
rows = {}
for f in floors:
    nodes = {}
    for p in glob.glob(f"{out}/{f}/trajectories/*.csv"):
        user = p.split("/")[-1][:-4]
        for r in csv.DictReader(open(p)):
            if r["truth_x"]:
                # The dead-reckoning heading: the one the shape and its ellipse test use.
                nodes[(user, r["t"])] = [float(r[k]) for k in ("odometry_theta", "truth_x", "truth_y")]
    rows[f] = []
    for l in csv.DictReader(open(f"{out}/{f}/loops.csv")):
        a, b = nodes.get((l["user_a"], l["t_a"])), nodes.get((l["user_b"], l["t_b"]))
        if l["kind"] != "fingerprint" or not a or not b:
            continue
        dx, dy = b[1] - a[1], b[2] - a[2]
        c, s = math.cos(a[0]), math.sin(a[0])
        rows[f].append((c * dx + s * dy, -s * dx + c * dy, abs(math.cos(b[0] - a[0])) >= parallel,
                        float(l["xy_variance"])))
rms = lambda v: math.sqrt(st.mean(x * x for x in v))
def inside(rs, ka, kc):
    return st.mean((u * u / (ka * v) + w * w / (kc * v) if p else (u * u + w * w) / v) <= 5.991
                   for u, w, p, v in rs)
def fit(rs):
    par = [r for r in rs if r[2]]
    ratio = st.median(r[1] ** 2 / r[3] for r in par) / st.median(r[0] ** 2 / r[3] for r in par)
    lo, hi = 0.01, 100.0
    for _ in range(60):
        m = math.sqrt(lo * hi)
        lo, hi = (m, hi) if inside(par, m, ratio * m) < 0.95 else (lo, m)
    return hi, ratio * hi
for f in floors:
    par = [r for r in rows[f] if r[2]]
    cross = [r for r in rows[f] if not r[2]]
    train = [r for g in floors if g != f for r in rows[g]]
    ka, kc = fit(train)
    print(f"{f}: {len(rows[f])} loops, {100 * len(par) / len(rows[f]):.0f} % parallel; RMS along / across: "
          f"parallel {rms([r[0] for r in par]):.2f} / {rms([r[1] for r in par]):.2f} m, crossing "
          f"{rms([r[0] for r in cross]):.2f} / {rms([r[1] for r in cross]):.2f} m; fold picks {ka:.2f} / "
          f"{kc:.2f}, held out {100 * inside(rows[f], ka, kc):.1f} % inside (round "
          f"{100 * inside(rows[f], 1, 1):.1f} %)")
ka, kc = fit([r for f in floors for r in rows[f]])
print(f"pooled: along {ka:.2f}, across {kc:.2f}")
PY
