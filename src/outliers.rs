//! False loop closures for robustness benchmarks, after Vertigo's `generateDataset.py` (Sünderhauf and
//! Protzel 2012), and the measures a benchmark reports: the vertex position RMSE against a reference
//! after one rigid alignment, and the shares of false loops rejected and true loops kept.
//!
//! Every false loop joins two vertices more than [`MIN_SEPARATION`] apart (in vertex order) with a
//! relative pose drawn uniformly from `[-10, 10] m x [-10, 10] m x [-pi, pi)` and the information of the
//! graph's own loops (its first loop edge's), in that loop's group, so a loss cannot tell them apart
//! by group or weight. One seed, one set of false loops.
use crate::error::{Error, Result};
use crate::graph::{EdgeKind, PoseGraph};
use crate::variables::Pose2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// False loops join vertices more than this many apart in vertex order.
pub const MIN_SEPARATION: usize = 10;
/// A local false loop's vertices are at most this many apart (and more than [`MIN_SEPARATION`]).
pub const LOCAL_SPAN: usize = 50;
/// Grouped false loops come in clusters of this many mutually consistent edges.
pub const GROUP_SIZE: usize = 10;

/// Which false loops, as Vertigo names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutlierKind {
    /// Uniformly random vertex pairs.
    Random,
    /// Pairs near each other: at most [`LOCAL_SPAN`] vertices apart.
    Local,
    /// Clusters of [`GROUP_SIZE`]: `(i + k, j + k)` for `k < GROUP_SIZE`, all with one measurement, so
    /// they agree with each other where the trajectory is straight.
    Grouped,
}

impl std::str::FromStr for OutlierKind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "random" => Ok(OutlierKind::Random),
            "local" => Ok(OutlierKind::Local),
            "grouped" => Ok(OutlierKind::Grouped),
            other => Err(format!(
                "unknown outlier kind {other:?} (random, local or grouped)"
            )),
        }
    }
}

/// A graph with false loops added, and which edges they are.
#[derive(Clone, Debug)]
pub struct WithOutliers {
    /// The graph: the input's vertices and edges, then the false loops.
    pub graph: PoseGraph,
    /// Indices of the false loops in `graph.edges()`.
    pub false_loops: Vec<usize>,
}

/// `graph` with `count` false loops of `kind` drawn with `seed`.
pub fn add_false_loops(
    graph: &PoseGraph,
    count: usize,
    kind: OutlierKind,
    seed: u64,
) -> Result<WithOutliers> {
    let n = graph.vertices().len();
    let span = match kind {
        OutlierKind::Grouped => MIN_SEPARATION + 2 * GROUP_SIZE,
        _ => MIN_SEPARATION + 1,
    };
    if n <= span {
        return Err(Error::Invalid(format!(
            "false loops need more than {span} vertices, the graph has {n}"
        )));
    }
    let template = graph
        .edges()
        .iter()
        .find(|e| e.kind == EdgeKind::Loop)
        .or_else(|| graph.edges().first())
        .ok_or_else(|| Error::Invalid("the graph has no edges to copy information from".into()))?;
    let info = template.information;
    let mut out = graph.clone();
    let group = if template.kind == EdgeKind::Loop {
        template.group
    } else {
        out.add_group(EdgeKind::Loop.name(), EdgeKind::Loop)
            .map_err(|e| Error::Invalid(e.to_string()))?
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut false_loops = Vec::with_capacity(count);
    let id = |k: usize| graph.vertices()[k].id;
    while false_loops.len() < count {
        let i = rng.random_range(0..n);
        let j = match kind {
            OutlierKind::Random | OutlierKind::Grouped => rng.random_range(0..n),
            OutlierKind::Local => {
                let d = rng.random_range(MIN_SEPARATION + 1..=LOCAL_SPAN);
                if rng.random::<bool>() {
                    i + d
                } else {
                    i.wrapping_sub(d)
                }
            }
        };
        let reach = if kind == OutlierKind::Grouped {
            GROUP_SIZE
        } else {
            1
        };
        if j >= n || i.abs_diff(j) <= MIN_SEPARATION + reach || i.max(j) + reach > n {
            continue;
        }
        let z = Pose2::new(
            rng.random_range(-10.0..10.0),
            rng.random_range(-10.0..10.0),
            rng.random_range(-PI..PI),
        );
        for k in 0..reach.min(count - false_loops.len()) {
            let e = out
                .add_edge_in(group, Some(id(i + k)), id(j + k), z, info)
                .map_err(|e| Error::Invalid(e.to_string()))?;
            false_loops.push(e);
        }
    }
    Ok(WithOutliers {
        graph: out,
        false_loops,
    })
}

/// The position RMSE of `poses` against `reference` after the rigid motion (rotation and translation,
/// Kabsch/Umeyama in 2-D) that best aligns them.
pub fn aligned_rmse(poses: &[Pose2], reference: &[Pose2]) -> f64 {
    assert_eq!(poses.len(), reference.len(), "one pose per reference pose");
    let n = poses.len().max(1) as f64;
    let mean = |p: &[Pose2]| {
        let (x, y) = p.iter().fold((0.0, 0.0), |(x, y), q| (x + q.x, y + q.y));
        (x / n, y / n)
    };
    let (ax, ay) = mean(poses);
    let (bx, by) = mean(reference);
    // The rotation maximising sum b . R a: angle atan2(sum a x b, sum a . b).
    let (mut dot, mut cross) = (0.0, 0.0);
    for (p, q) in poses.iter().zip(reference) {
        let (px, py, qx, qy) = (p.x - ax, p.y - ay, q.x - bx, q.y - by);
        dot += px * qx + py * qy;
        cross += px * qy - py * qx;
    }
    let (s, c) = cross.atan2(dot).sin_cos();
    let sq: f64 = poses
        .iter()
        .zip(reference)
        .map(|(p, q)| {
            let (px, py) = (p.x - ax, p.y - ay);
            let (rx, ry) = (c * px - s * py + bx, s * px + c * py + by);
            (rx - q.x).powi(2) + (ry - q.y).powi(2)
        })
        .sum();
    (sq / n).sqrt()
}

/// The diagonal of the positions' bounding box.
pub fn extent(poses: &[Pose2]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in poses {
        lo = [lo[0].min(p.x), lo[1].min(p.y)];
        hi = [hi[0].max(p.x), hi[1].max(p.y)];
    }
    ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2)).sqrt()
}

/// How a solve's edge weights split the loops: the share of `false_loops` whose weight is below
/// [`crate::optimizers::REJECTED_BELOW`], and of the other loop edges whose weight is not.
pub fn rejection_shares(graph: &PoseGraph, weights: &[f64], false_loops: &[usize]) -> (f64, f64) {
    let rejected = |k: usize| {
        weights
            .get(k)
            .is_some_and(|&w| w < crate::optimizers::REJECTED_BELOW)
    };
    let mut is_false = vec![false; graph.edges().len()];
    for &k in false_loops {
        is_false[k] = true;
    }
    let false_rejected = false_loops.iter().filter(|&&k| rejected(k)).count();
    let (mut true_loops, mut true_kept) = (0, 0);
    for (k, e) in graph.edges().iter().enumerate() {
        if e.kind == EdgeKind::Loop && !is_false[k] {
            true_loops += 1;
            true_kept += usize::from(!rejected(k));
        }
    }
    let share = |a: usize, b: usize| if b == 0 { 1.0 } else { a as f64 / b as f64 };
    (
        share(false_rejected, false_loops.len()),
        share(true_kept, true_loops),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::GridWorld;

    #[test]
    fn false_loops_follow_the_recipe_and_the_seed() {
        let g = GridWorld {
            poses: 200,
            ..Default::default()
        }
        .generate()
        .graph;
        for kind in [
            OutlierKind::Random,
            OutlierKind::Local,
            OutlierKind::Grouped,
        ] {
            let a = add_false_loops(&g, 35, kind, 7).unwrap();
            let b = add_false_loops(&g, 35, kind, 7).unwrap();
            assert_eq!(a.false_loops.len(), 35);
            assert_eq!(a.graph.edges(), b.graph.edges(), "{kind:?}");
            assert_eq!(a.graph.edges().len(), g.edges().len() + 35);
            for &k in &a.false_loops {
                let e = &a.graph.edges()[k];
                let (i, j) = (e.from.unwrap(), e.to);
                assert!(i.abs_diff(j) > MIN_SEPARATION, "{kind:?}: {i} {j}");
                if kind == OutlierKind::Local {
                    assert!(i.abs_diff(j) <= LOCAL_SPAN);
                }
                assert_eq!(e.kind, EdgeKind::Loop);
                assert!(e.measurement.x.abs() <= 10.0 && e.measurement.y.abs() <= 10.0);
            }
        }
        let grouped = add_false_loops(&g, 20, OutlierKind::Grouped, 1).unwrap();
        let e: Vec<_> = grouped
            .false_loops
            .iter()
            .map(|&k| &grouped.graph.edges()[k])
            .collect();
        assert!(e[..GROUP_SIZE]
            .iter()
            .all(|x| x.measurement == e[0].measurement));
        assert_eq!(e[1].from.unwrap(), e[0].from.unwrap() + 1);
    }

    #[test]
    fn alignment_removes_a_rigid_motion() {
        let a: Vec<Pose2> = (0..50)
            .map(|k| Pose2::new(k as f64, (k * k) as f64 * 0.1, 0.0))
            .collect();
        let moved: Vec<Pose2> = a
            .iter()
            .map(|p| {
                let (s, c) = 0.7f64.sin_cos();
                Pose2::new(c * p.x - s * p.y + 3.0, s * p.x + c * p.y - 2.0, 0.0)
            })
            .collect();
        assert!(aligned_rmse(&moved, &a) < 1e-9);
        let mut off = moved.clone();
        off[0].x += 5.0;
        assert!(aligned_rmse(&off, &a) > 0.1);
        assert!((extent(&a) - (49f64.powi(2) + 240.1f64.powi(2)).sqrt()).abs() < 1e-9);
    }
}
