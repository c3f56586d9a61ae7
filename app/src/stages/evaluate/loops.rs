//! How right the loops are, where there is ground truth: each kept loop's two nodes are put at the ground
//! truth interpolated at their times, and the distance between them is the loop's error (a loop claims
//! zero). Per loop kind and for all loops: the share within 3, 5 and 10 m, the median, the same shares
//! weighted by each edge's information in the graph, how many loops lie inside their own 95 % ellipse
//! (`u^2 / v_u + w^2 / v_w <= 5.991`, the truth offset `(u, w)` along and across the first node's
//! heading, `v_u, v_w` the loop's variance with its shape), and how many walks a loop within 5 m joins.
use super::{ground_truth_at, quantile};
use crate::dataset::UserLog;
use crate::stages::loops::{LoopEdge, LoopKind};
use crate::stages::motion::Track;
use serde::Serialize;

/// chi2 with 2 degrees of freedom at 0.95.
const CHI2_2_95: f64 = 5.991;

/// The precision of one set of loops.
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct LoopPrecision {
    /// `fingerprint`, `turning` or `all`.
    pub kind: String,
    /// Number of loops of the kind kept.
    pub loops: usize,
    /// Those with ground truth at both ends.
    pub scored: usize,
    /// Share of the scored loops whose truth distance between the ends is at most 3 m, 0 to 1.
    pub within_3m: Option<f64>,
    /// Share of the scored loops whose truth distance between the ends is at most 5 m, 0 to 1.
    pub within_5m: Option<f64>,
    /// Share of the scored loops whose truth distance between the ends is at most 10 m, 0 to 1.
    pub within_10m: Option<f64>,
    /// Median truth distance between the two ends, m.
    pub median: Option<f64>,
    /// The shares weighted by each loop's information in the graph (`1 / graph variance`).
    pub weighted_within_3m: Option<f64>,
    /// The share within 5 m, weighted by information.
    pub weighted_within_5m: Option<f64>,
    /// Share of loops whose truth distance lies inside their own 95 % ellipse.
    pub inside_own_95: Option<f64>,
    /// Share of the walks with ground truth that a loop within 5 m joins (as either end): 0 when no
    /// loop is scored. The figures above are `None` (`null` in report.json) then: a share or median
    /// of no loops does not exist.
    pub walks_joined_5m: f64,
}

/// Each loop's two ends at the ground truth interpolated at their times (`None` where a walk has none).
pub fn truth_ends(
    loops: &[LoopEdge],
    tracks: &[Track],
    logs: &[&UserLog],
) -> Vec<Option<([f64; 2], [f64; 2])>> {
    let at = |track: usize, node: usize| {
        ground_truth_at(&logs[track].ground_truth, tracks[track].nodes[node].t)
    };
    loops
        .iter()
        .map(|l| Some((at(l.a.track, l.a.node)?, at(l.b.track, l.b.node)?)))
        .collect()
}

/// The precision of `loops` on `tracks` (one log each), per kind and for all; `None` without ground truth.
pub fn loop_precision(
    loops: &[LoopEdge],
    tracks: &[Track],
    logs: &[&UserLog],
) -> Option<Vec<LoopPrecision>> {
    let with_truth = logs.iter().filter(|l| !l.ground_truth.is_empty()).count();
    if with_truth == 0 {
        return None;
    }
    // Each scored loop with its truth distance, and whether the truth lies in its own 95 % ellipse,
    // the shape in its first node's frame.
    let scored: Vec<(&LoopEdge, f64, bool)> = loops
        .iter()
        .zip(truth_ends(loops, tracks, logs))
        .filter_map(|(l, ends)| {
            let (a, b) = ends?;
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let (s, c) = tracks[l.a.track].nodes[l.a.node].pose.theta.sin_cos();
            let (along, across) = (c * dx + s * dy, -s * dx + c * dy);
            let [ka, kc] = l.shape.map(|k| k * l.xy_variance);
            let inside = along * along / ka + across * across / kc <= CHI2_2_95;
            Some((l, dx.hypot(dy), inside))
        })
        .collect();
    let of = |kind: &str, pick: &dyn Fn(&LoopEdge) -> bool| {
        let n = loops.iter().filter(|l| pick(l)).count();
        let mine: Vec<&(&LoopEdge, f64, bool)> = scored.iter().filter(|(l, ..)| pick(l)).collect();
        // A share of nothing does not exist; sums start at +0 (an empty f64 sum is -0).
        let of_scored = |v: f64| (!mine.is_empty()).then_some(v);
        let share = |m: f64| {
            of_scored(mine.iter().filter(|(_, d, _)| *d <= m).count() as f64 / mine.len() as f64)
        };
        let info = |l: &LoopEdge| 1.0 / l.graph_variance();
        let total_info = mine.iter().fold(0.0, |s, (l, ..)| s + info(l));
        let weighted = |m: f64| {
            let within =
                (mine.iter().filter(|(_, d, _)| *d <= m)).fold(0.0, |s, (l, ..)| s + info(l));
            of_scored(within / total_info.max(f64::MIN_POSITIVE))
        };
        let mut d: Vec<f64> = mine.iter().map(|(_, d, _)| *d).collect();
        d.sort_by(f64::total_cmp);
        let mut joined: Vec<usize> = mine
            .iter()
            .filter(|(_, d, _)| *d <= 5.0)
            .flat_map(|(l, ..)| [l.a.track, l.b.track])
            .collect();
        joined.sort_unstable();
        joined.dedup();
        let inside = mine.iter().filter(|(.., inside)| *inside).count();
        LoopPrecision {
            kind: kind.into(),
            loops: n,
            scored: mine.len(),
            within_3m: share(3.0),
            within_5m: share(5.0),
            within_10m: share(10.0),
            median: of_scored(quantile(&d, 0.5)),
            weighted_within_3m: weighted(3.0),
            weighted_within_5m: weighted(5.0),
            inside_own_95: of_scored(inside as f64 / mine.len().max(1) as f64),
            walks_joined_5m: joined.len() as f64 / with_truth as f64,
        }
    };
    let mut out = vec![of("all", &|_| true)];
    for (kind, name) in [
        (LoopKind::Fingerprint, "fingerprint"),
        (LoopKind::Turning, "turning"),
    ] {
        if loops.iter().any(|l| l.kind == kind) {
            out.push(of(name, &|l: &LoopEdge| l.kind == kind));
        }
    }
    Some(out)
}

/// `12.3 %`, or `–` for a share that does not exist.
pub fn percent(share: Option<f64>) -> String {
    share.map_or("–".into(), |v| format!("{:.1} %", 100.0 * v))
}

/// A markdown table of the rows.
pub fn table(rows: &[LoopPrecision]) -> String {
    let mut s = String::from(
        "| loops | kept | scored | within 3 m | within 5 m | within 10 m | median (m) | within 5 m, by information | inside own 95 % ellipse | walks joined within 5 m |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.kind,
            r.loops,
            r.scored,
            percent(r.within_3m),
            percent(r.within_5m),
            percent(r.within_10m),
            r.median.map_or("–".into(), |m| format!("{m:.2}")),
            percent(r.weighted_within_5m),
            percent(r.inside_own_95),
            percent(Some(r.walks_joined_5m))
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::GroundTruth;
    use crate::stages::loops::test_support::track;
    use crate::stages::loops::NodeRef;

    #[test]
    fn loops_are_scored_at_the_truth_of_both_ends() {
        // Two walks along y = 0 and y = 4 (truth), odometry the same; loops at 0, 4 and 12 m apart.
        let tracks = vec![
            track(&[(0.0, 0.0, 0.0), (10.0, 0.0, 0.0)]),
            track(&[(0.0, 4.0, 0.0), (10.0, 4.0, 0.0)]),
        ];
        let truth = |y: f64| UserLog {
            ground_truth: vec![
                GroundTruth { t: 0.0, x: 0.0, y },
                GroundTruth { t: 1.0, x: 10.0, y },
            ],
            ..Default::default()
        };
        let logs = [truth(0.0), truth(4.0)];
        let refs: Vec<&UserLog> = logs.iter().collect();
        let edge = |a: (usize, usize), b: (usize, usize), v: f64| LoopEdge {
            a: NodeRef {
                track: a.0,
                node: a.1,
            },
            b: NodeRef {
                track: b.0,
                node: b.1,
            },
            kind: LoopKind::Fingerprint,
            similarity: 0.9,
            xy_variance: v,
            shape: [1.0, 1.0],
            share: 1.0,
            fitness: None,
        };
        // 0 m (inside any ellipse), 4 m (inside at v = 4: 16 <= 23.96), sqrt(116) = 10.8 m (outside).
        let loops = [
            edge((0, 0), (0, 1), 1.0),
            edge((0, 0), (1, 0), 4.0),
            edge((0, 1), (1, 0), 1.0),
        ];
        let p = &loop_precision(&loops, &tracks, &refs).unwrap()[0];
        assert_eq!((p.loops, p.scored), (3, 3));
        // The first is a same-walk loop 10 m apart in truth.
        let near = |v: Option<f64>, want: f64| (v.unwrap() - want).abs() < 1e-12;
        assert!(near(p.within_5m, 1.0 / 3.0), "{p:?}");
        assert!(near(p.within_10m, 2.0 / 3.0));
        assert!(near(p.median, 10.0));
        assert!(near(p.inside_own_95, 1.0 / 3.0));
        // By information: 1/4 of (1 + 1/4 + 1).
        assert!(near(p.weighted_within_5m, 0.25 / 2.25));
        assert_eq!(p.walks_joined_5m, 1.0);
        // Shaped along the walks (heading 0, along x): the 4 m offset across them (y) is outside an
        // ellipse long in x (16 / 0.5 > 5.991 at v = 4 x 0.125) and inside one long in y.
        let shaped = |shape: [f64; 2]| {
            let l = LoopEdge {
                shape,
                ..edge((0, 0), (1, 0), 4.0)
            };
            loop_precision(&[l], &tracks, &refs).unwrap()[0].inside_own_95
        };
        assert_eq!(shaped([4.0, 0.125]), Some(0.0));
        assert_eq!(shaped([0.125, 4.0]), Some(1.0));
        // With none scored, no figure exists (and none is -0).
        let none = &loop_precision(&[], &tracks, &refs).unwrap()[0];
        assert_eq!(
            (none.median, none.within_5m, none.weighted_within_3m),
            (None, None, None)
        );
    }
}
