//! Whether the estimate can be trusted, without ground truth: the loops are held out a fold at a time,
//! and the solve without them must predict them better than dead reckoning does (beyond the paper).
//!
//! For folds `F_1..F_k` of the `n` tested loops, in contiguous blocks in the graph's order (loop `i` in
//! fold `i k / n`, so a loop's near-duplicates along the same walks are held out with it):
//!
//! ```text
//! cost_estimate = sum_f sum_{l in F_f} rho(e_l(x_{-f})^T Omega_l e_l(x_{-f}))  (x_{-f}: solved without F_f)
//! cost_dead     = sum_l rho(e_l(x_0)^T Omega_l e_l(x_0))      (x_0: dead reckoning, solved with no loop)
//! trusted      <=> cost_estimate <= cost_dead - min_gain
//! ```
//!
//! `rho` is the loops' robust loss in the solve (the identity without one): a loop the solve
//! down-weights as wrong counts as little held out as in the solve.
//!
//! Dead reckoning is the solve without the tested loops, the start protocol's links made to agree with
//! where it starts the walks: the odometry, anchored and chained where the protocol does so.
//!
//! On a small building a few loops that agree with each other but are wrong (all in one place, say)
//! turn the walks; the others do not then confirm them, and the held-out chi2 does not drop.
use rfslam_graph::graph::{edge_chi2, PoseGraph};
use rfslam_graph::variables::Pose2;
use serde::{Deserialize, Serialize};

/// What the trust check found (`report.json`'s `trust`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrustReport {
    /// The loops tested (WiFi and turning loops; links, anchors and chains are kept in every solve).
    pub loops: usize,
    /// The folds they were split into.
    pub folds: usize,
    /// The held-out loops' cost at the solves without them (`cost_estimate` above: their chi2 through
    /// the loop loss); null when nothing was tested.
    pub held_out_cost: Option<f64>,
    /// Their cost at dead reckoning (`cost_dead` above); null when nothing was tested.
    pub dead_reckoning_cost: Option<f64>,
    /// Whether the estimate is trusted; null when the check did not run (the graph too large).
    pub trusted: Option<bool>,
    /// Whether the estimate written is dead reckoning because the solve was not trusted.
    pub fell_back: bool,
    /// In words.
    pub reason: String,
}

impl TrustReport {
    /// `dead_reckoning_cost - held_out_cost`: how much better the solve predicts loops it did not see
    /// (sort a batch by it; null when nothing was tested).
    pub fn gain(&self) -> Option<f64> {
        Some(self.dead_reckoning_cost? - self.held_out_cost?)
    }
}

/// The held-out cost of the edges `tested` of `graph` (indices into its edges, ascending), split into
/// `folds` contiguous folds, and their cost at dead reckoning: the solve without them, with each edge of
/// `links` (the start protocol's links between walks) measuring what the graph's own poses say. An
/// edge's cost is `rho` of its chi2; `solve` solves a graph. Returns the held-out cost, the
/// dead-reckoning cost, and the dead-reckoning graph and poses.
pub fn held_out_cost<E>(
    graph: &PoseGraph,
    tested: &[usize],
    links: &[usize],
    folds: usize,
    rho: &dyn Fn(f64) -> f64,
    solve: &mut dyn FnMut(&PoseGraph) -> Result<Vec<Pose2>, E>,
) -> Result<HeldOut, E> {
    let is_tested = |i: usize| tested.binary_search(&i).ok();
    let without = |drop: &dyn Fn(usize) -> bool| {
        let mut g = graph.clone();
        g.retain_edges(|i, _| is_tested(i).is_none_or(|k| !drop(k)));
        g
    };
    let mut dead = graph.clone();
    let poses = graph.poses();
    for &i in links {
        let e = &graph.edges()[i];
        let from = e.from.map_or(Pose2::IDENTITY, |f| poses[f]);
        dead.set_measurement(i, from.between(&poses[e.to]));
    }
    dead.retain_edges(|i, _| is_tested(i).is_none());
    let dead_graph = dead;
    let dead = solve(&dead_graph)?;
    let cost = |k: usize, poses: &[Pose2]| rho(edge_chi2(&graph.edges()[tested[k]], poses));
    let at_dead = (0..tested.len()).fold(0.0, |s, k| s + cost(k, &dead));
    let n = tested.len();
    let mut held_out = 0.0;
    for f in 0..folds {
        let poses = solve(&without(&|k| k * folds / n == f))?;
        held_out += (0..n)
            .filter(|k| k * folds / n == f)
            .fold(0.0, |s, k| s + cost(k, &poses));
    }
    Ok(HeldOut {
        cost: held_out,
        dead_reckoning_cost: at_dead,
        dead_reckoning: dead_graph,
        dead_reckoning_poses: dead,
    })
}

/// What [`held_out_cost`] found.
pub struct HeldOut {
    /// The held-out loops' cost at the solves without them.
    pub cost: f64,
    /// Their cost at dead reckoning.
    pub dead_reckoning_cost: f64,
    /// The dead-reckoning graph: without the tested loops, the links agreeing with the start.
    pub dead_reckoning: PoseGraph,
    /// Its solution.
    pub dead_reckoning_poses: Vec<Pose2>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use rfslam_graph::graph::EdgeKind;
    use rfslam_graph::Information;

    /// Two laps of a square of 4 m sides in 1 m steps, that the odometry bends by `bend` rad a step, and
    /// `loops` (measured relative poses between node pairs).
    fn square(bend: f64, loops: &[(u64, u64, Pose2)]) -> PoseGraph {
        let mut g = PoseGraph::new();
        let step = |k: u64| {
            let turn = if k % 4 == 3 {
                std::f64::consts::FRAC_PI_2
            } else {
                0.0
            };
            Pose2::new(1.0, 0.0, turn + bend)
        };
        let mut pose = Pose2::IDENTITY;
        for k in 0..=32 {
            g.add_vertex(k, pose).unwrap();
            pose = pose.compose(&step(k));
        }
        let info = Information::from_variances([0.04, 0.04, 0.01]).unwrap();
        for k in 0..32 {
            g.add_edge(Some(k), k + 1, step(k), info, EdgeKind::Odometry)
                .unwrap();
        }
        for &(a, b, m) in loops {
            g.add_edge(Some(a), b, m, info, EdgeKind::Loop).unwrap();
        }
        g.set_fixed(0, true).unwrap();
        g
    }

    fn solve(g: &PoseGraph) -> Result<Vec<Pose2>, String> {
        let backend = rfslam_graph::backends::by_name("rust").map_err(|e| e.to_string())?;
        let opts = rfslam_graph::optimizers::SolverOptions::default();
        let s = rfslam_graph::optimizers::solve(g, backend.as_ref(), &opts)
            .map_err(|e| e.to_string())?;
        Ok(s.poses)
    }

    fn tested(g: &PoseGraph) -> Vec<usize> {
        (g.edges().iter().enumerate())
            .filter(|(_, e)| e.kind == EdgeKind::Loop)
            .map(|(i, _)| i)
            .collect()
    }

    #[test]
    fn right_loops_predict_each_other_and_a_wrong_one_is_not_confirmed() {
        // A drifting odometry; in truth node k + 16 is where node k was, a lap before.
        let right: Vec<(u64, u64, Pose2)> = (0..8)
            .map(|k| (2 * k, 2 * k + 16, Pose2::IDENTITY))
            .collect();
        let g = square(0.05, &right);
        let h = held_out_cost(&g, &tested(&g), &[], 4, &|s| s, &mut solve).unwrap();
        let (held, dead) = (h.cost, h.dead_reckoning_cost);
        assert!(
            held < dead - 2.0,
            "right loops: held out {held}, dead reckoning {dead}"
        );
        // Loops that contradict each other: none predicts the others.
        let wrong: Vec<(u64, u64, Pose2)> = (0..8)
            .map(|k| {
                let (s, c) = (k as f64 * 2.0).sin_cos();
                (2 * k, 2 * k + 16, Pose2::new(3.0 * c, 3.0 * s, 0.0))
            })
            .collect();
        let g = square(0.05, &wrong);
        let h = held_out_cost(&g, &tested(&g), &[], 4, &|s| s, &mut solve).unwrap();
        let (held, dead) = (h.cost, h.dead_reckoning_cost);
        assert!(
            held > dead - 2.0,
            "wrong loops: held out {held}, dead reckoning {dead}"
        );
    }
}
