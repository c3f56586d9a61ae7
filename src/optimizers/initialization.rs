//! A near-optimal initial guess for planar pose graphs, shared by every backend: LAGO (Carlone, Aragues,
//! Castellanos, Bona, "A fast and accurate approximation for planar pose graph optimization", IJRR 2014).
//!
//! Orientations first, by linear least squares over every edge's heading residual
//! `theta_j - theta_i - (dtheta_ij + 2 pi k_ij)`, weighted by the heading's marginal information
//! `w = 1 / (Omega^-1)_33`, where `k_ij` unwraps the measurement against the headings composed along a
//! shortest-path forest (an edge's length its heading variance `1 / w`) rooted at the anchors (fixed
//! vertices, and the world origin for priors). Then positions, by a second linear solve: with the headings held, g2o's translation residual
//! `R(dth)^T (R_i^T (t_j - t_i) - dt)` is affine in the positions, so one Gauss–Newton step from
//! `t = 0` is its exact minimum. Both solves use the sparse Cholesky on the graph's block graph, with
//! 1x1 and 2x2 blocks, in the fill-reducing order the minimiser's 3x3 system uses (found once).
use super::SolverOptions;
use crate::graph::PoseGraph;
use crate::linear::ordering::{amd_order, Analysis, BlockPermutation};
use crate::linear::{BlockPattern, FillOrdering, NormalSolver, SparseCholesky};
use crate::residuals::edge_error_and_jacobians;
use crate::variables::{wrap_angle, Pose2};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::f64::consts::TAU;

/// Where the minimiser starts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialGuess {
    /// LAGO when no edge has a robust loss (a linear estimate has no loss, so one outlier would bend
    /// it) and its result has a lower chi2 than the graph's own poses; the graph's own poses otherwise.
    #[default]
    Auto,
    /// The graph's own poses: a g2o file's vertices (for the standard datasets, composed odometry), or
    /// the odometry chain where the file has none. Ceres's behaviour.
    Odometry,
    /// LAGO: headings, then positions, by two linear least-squares solves.
    Lago,
}

crate::names!(InitialGuess, "initial guess" {
    Auto => "auto",
    Odometry => "odometry",
    Lago => "lago",
});

/// What the initial guess did, for the summary.
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct InitSummary {
    /// What was asked for (`auto`, `odometry`, `lago`).
    pub requested: String,
    /// What the minimiser started from (`odometry` or `lago`).
    pub used: String,
    /// Why, in words (`auto` explains its choice).
    pub reason: String,
    /// chi2 at the starting point the minimiser was given.
    pub chi2: f64,
    /// Time spent computing it, s.
    pub seconds: f64,
}

/// The poses the minimiser starts from, for a graph whose gauge is fixed, and what was done. `analysis`
/// is the minimiser's (when it has one), whose block order the initial guess's solves reuse.
pub(crate) fn initial_poses(
    graph: &PoseGraph,
    options: &SolverOptions,
    analysis: Option<&Analysis>,
) -> Result<(Vec<Pose2>, InitSummary), String> {
    let start = std::time::Instant::now();
    let lago = || -> Result<Vec<Pose2>, String> {
        let (pattern, _, _) = BlockPattern::of_free_poses(graph);
        match analysis {
            Some(a) => lago(graph, options, &pattern, (a.ordering, &a.blocks)),
            None => {
                let blocks = amd_order(pattern.block_symbolic())?;
                lago(graph, options, &pattern, (FillOrdering::Amd, &blocks))
            }
        }
    };
    let (poses, mut s) = choose(graph, options, ("LAGO", "lago", "as asked"), lago)?;
    s.seconds = start.elapsed().as_secs_f64();
    Ok((poses, s))
}

/// The start `options.init` asks for: the graph's own poses, or a linear initial guess (`linear`,
/// named `label` in the reasons and `used` in the summary), which `auto` takes when no loss is robust
/// and it lowers chi2.
pub(crate) fn choose<P: crate::residuals::Residual>(
    graph: &PoseGraph<P>,
    options: &SolverOptions,
    (label, used, as_asked): (&str, &str, &str),
    linear: impl FnOnce() -> Result<Vec<P>, String>,
) -> Result<(Vec<P>, InitSummary), String> {
    let given = graph.poses();
    let given_chi2 = graph.chi2_at(&given);
    let mut s = InitSummary {
        requested: options.init.name().into(),
        used: "odometry".into(),
        chi2: given_chi2,
        ..Default::default()
    };
    let robust = options
        .robust
        .per_group(graph)
        .iter()
        .any(|l| l.is_some_and(|l| l.nontrivial().is_some()));
    let poses = match options.init {
        InitialGuess::Odometry => {
            s.reason = "the graph's own poses, as asked".into();
            given
        }
        InitialGuess::Auto if robust => {
            s.reason = format!("the graph's own poses: some edges have a robust loss, which {label}'s linear solves cannot apply");
            given
        }
        InitialGuess::Lago => {
            let poses = linear()?;
            s.used = used.into();
            s.reason = as_asked.into();
            s.chi2 = graph.chi2_at(&poses);
            poses
        }
        InitialGuess::Auto => match linear() {
            Err(why) => {
                s.reason = format!("the graph's own poses: {label} failed ({why})");
                given
            }
            Ok(poses) => {
                let chi2 = graph.chi2_at(&poses);
                if chi2 < given_chi2 {
                    s.used = used.into();
                    s.reason = format!(
                        "{label}'s chi2 {chi2:.6e} is below the graph's own {given_chi2:.6e}"
                    );
                    s.chi2 = chi2;
                    poses
                } else {
                    s.reason = format!("the graph's own poses: their chi2 {given_chi2:.6e} is already at or below {label}'s {chi2:.6e}");
                    given
                }
            }
        },
    };
    Ok((poses, s))
}

/// The heading's marginal information `1 / (Omega^-1)_33` of an edge.
fn heading_information(omega: &Matrix3<f64>) -> f64 {
    omega
        .try_inverse()
        .map_or(omega[(2, 2)], |c| 1.0 / c[(2, 2)])
}

/// Adds `m[r][c]` (`r, c < bs`) for the pair of free blocks `(a, b)` into `h`: both diagonal blocks get
/// their own terms, the block above the diagonal the coupling.
pub(super) struct Assembler<'a> {
    pub(super) pattern: &'a BlockPattern,
    pub(super) h: Vec<f64>,
    pub(super) rhs: Vec<f64>,
}

impl<'a> Assembler<'a> {
    /// A zero system on `pattern`.
    pub(super) fn new(pattern: &'a BlockPattern) -> Self {
        Assembler {
            pattern,
            h: vec![0.0; pattern.nnz()],
            rhs: vec![0.0; pattern.dim()],
        }
    }

    pub(super) fn diagonal(&mut self, a: u32, r: usize, c: usize, v: f64) {
        if r <= c {
            let off = self.pattern.diagonal_offset(a);
            self.pattern.add_entry(&mut self.h, a, off, r, c, v);
        }
    }

    /// `v` at `(r, c)` of block `(a, b)` (and so `(c, r)` of `(b, a)`), `a != b`.
    pub(super) fn coupling(
        &mut self,
        a: u32,
        b: u32,
        r: usize,
        c: usize,
        v: f64,
    ) -> Result<(), String> {
        let (lo, hi, r, c) = if a < b { (a, b, r, c) } else { (b, a, c, r) };
        let off = self
            .pattern
            .off_diagonal_offset(lo, hi)
            .ok_or("an edge has no block in the pattern")?;
        self.pattern.add_entry(&mut self.h, hi, off, r, c, v);
        Ok(())
    }

    fn solve(self, solver: &mut SparseCholesky, what: &str) -> Result<Vec<f64>, String> {
        let mut x = self.rhs.clone();
        self.solve_for(solver, what, &mut x)?;
        Ok(x)
    }

    /// Factorises and solves for `x` (the right-hand side on entry), which must come back finite.
    pub(super) fn solve_for(
        &self,
        solver: &mut SparseCholesky,
        what: &str,
        x: &mut [f64],
    ) -> Result<(), String> {
        if !solver.factorize(&self.h) {
            return Err(format!("the {what} system is singular"));
        }
        solver.solve_in_place(x);
        if x.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(format!("the {what} solve gave non-finite values"))
        }
    }
}

/// LAGO's poses for a graph whose every component is anchored (a fixed vertex or a prior), with the
/// fill-reducing order of its free poses' block graph.
pub(crate) fn lago(
    graph: &PoseGraph,
    options: &SolverOptions,
    pattern: &BlockPattern,
    order: (FillOrdering, &BlockPermutation),
) -> Result<Vec<Pose2>, String> {
    let edges = graph.edges();
    let (_, block_of, free) = BlockPattern::of_free_poses(graph);
    if free.is_empty() {
        return Ok(graph.poses());
    }
    let headings = spanning_headings(graph)?;

    // Phase 1: one heading per free vertex, on the block graph with 1x1 blocks.
    let p1 = pattern.resized(1);
    let mut solver = SparseCholesky::with_blocks(p1.clone(), options.threads, order.0, order.1)?;
    let mut sys = Assembler {
        pattern: &p1,
        h: vec![0.0; p1.nnz()],
        rhs: vec![0.0; p1.dim()],
    };
    for e in edges {
        let w = heading_information(e.information.matrix());
        let th_i = e.from.map_or(0.0, |i| headings[i]);
        let th_j = headings[e.to];
        let dz = e.measurement.theta;
        let d = dz + TAU * ((th_j - th_i - dz) / TAU).round();
        // Residual theta_j - theta_i - d; a fixed end (or the origin) moves to the right-hand side.
        match (e.from.and_then(|i| block_of[i]), block_of[e.to]) {
            (Some(a), Some(c)) => {
                sys.diagonal(a, 0, 0, w);
                sys.diagonal(c, 0, 0, w);
                sys.coupling(a, c, 0, 0, -w)?;
                sys.rhs[c as usize] += w * d;
                sys.rhs[a as usize] -= w * d;
            }
            (None, Some(c)) => {
                sys.diagonal(c, 0, 0, w);
                sys.rhs[c as usize] += w * (th_i + d);
            }
            (Some(a), None) => {
                sys.diagonal(a, 0, 0, w);
                sys.rhs[a as usize] += w * (th_j - d);
            }
            (None, None) => {}
        }
    }
    let theta = sys
        .solve(&mut solver, "heading")
        .map_err(|e| format!("{e}: some component's headings are anchored by nothing (a position-only prior cannot fix them)"))?;
    drop(solver);
    let mut poses = graph.poses();
    for (blk, &v) in free.iter().enumerate() {
        poses[v] = Pose2::new(0.0, 0.0, theta[blk]);
    }

    // Phase 2: positions, headings held. The translation residual is affine in the positions, so its
    // least squares from t = 0 is one linear solve, on the block graph with 2x2 blocks.
    let p2 = pattern.resized(2);
    let mut solver = SparseCholesky::with_blocks(p2.clone(), options.threads, order.0, order.1)?;
    let mut sys = Assembler {
        pattern: &p2,
        h: vec![0.0; p2.nnz()],
        rhs: vec![0.0; p2.dim()],
    };
    for e in edges {
        let lin = edge_error_and_jacobians(e.from.map(|i| &poses[i]), &poses[e.to], &e.measurement);
        let u = e.information.sqrt_upper();
        let r = u * lin.e;
        let ends = [
            (e.from.and_then(|i| block_of[i]), u * lin.d_xi),
            (block_of[e.to], u * lin.d_xj),
        ];
        for (k, (bk, ak)) in ends.iter().enumerate() {
            let Some(a) = *bk else { continue };
            for x in 0..2 {
                // -A^T r: the held headings' residuals enter through U's coupling of the rows.
                sys.rhs[2 * a as usize + x] -= (0..3).map(|q| ak[(q, x)] * r[q]).sum::<f64>();
                for y in 0..2 {
                    let v: f64 = (0..3).map(|q| ak[(q, x)] * ak[(q, y)]).sum();
                    sys.diagonal(a, x, y, v);
                }
            }
            if k == 0 {
                if let (Some(b), am) = (ends[1].0, &ends[1].1) {
                    for x in 0..2 {
                        for y in 0..2 {
                            let v: f64 = (0..3).map(|q| ak[(q, x)] * am[(q, y)]).sum();
                            sys.coupling(a, b, x, y, v)?;
                        }
                    }
                }
            }
        }
    }
    let t = sys.solve(&mut solver, "position")?;
    for (blk, &v) in free.iter().enumerate() {
        poses[v] = Pose2::new(t[2 * blk], t[2 * blk + 1], wrap_angle(poses[v].theta));
    }
    Ok(poses)
}

/// Headings composed along a shortest-path forest from the anchors, an edge's length its heading's
/// variance `1 / w` (so the composition is as certain as it can be, and an edge that hardly measures a
/// heading, such as a fingerprint loop, is used last): fixed vertices keep theirs, the world origin
/// (heading 0) roots the priors. Unwrapped, so each chord's `2 pi k` can be read off against them.
fn spanning_headings(graph: &PoseGraph) -> Result<Vec<f64>, String> {
    let n = graph.vertices().len();
    let edges = graph.edges();
    let variance: Vec<f64> = edges
        .iter()
        .map(|e| {
            let w = heading_information(e.information.matrix());
            if w > 0.0 && w.is_finite() {
                (1.0 / w).min(1e300)
            } else {
                1e300
            }
        })
        .collect();
    let mut adjacency: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (k, e) in edges.iter().enumerate() {
        adjacency[e.to].push(k as u32);
        if let Some(i) = e.from {
            adjacency[i].push(k as u32);
        }
    }
    let mut dist = vec![f64::INFINITY; n];
    let mut heading = vec![0.0; n];
    let mut done = vec![false; n];
    // Min-heap on (distance, vertex); distances are non-negative, so their bits order as they do.
    let mut heap = BinaryHeap::new();
    struct Search<'a> {
        dist: &'a mut [f64],
        heading: &'a mut [f64],
        heap: &'a mut BinaryHeap<Reverse<(u64, usize)>>,
    }
    impl Search<'_> {
        fn relax(&mut self, v: usize, d: f64, th: f64) {
            if d < self.dist[v] {
                self.dist[v] = d;
                self.heading[v] = th;
                self.heap.push(Reverse((d.to_bits(), v)));
            }
        }
    }
    let mut search = Search {
        dist: &mut dist,
        heading: &mut heading,
        heap: &mut heap,
    };
    for (i, v) in graph.vertices().iter().enumerate() {
        if v.fixed {
            search.relax(i, 0.0, v.pose.theta);
        }
    }
    for (k, e) in edges.iter().enumerate() {
        if e.from.is_none() {
            search.relax(e.to, variance[k], e.measurement.theta);
        }
    }
    while let Some(Reverse((_, v))) = search.heap.pop() {
        if std::mem::replace(&mut done[v], true) {
            continue;
        }
        let (th, dv) = (search.heading[v], search.dist[v]);
        for &k in &adjacency[v] {
            let e = &edges[k as usize];
            let Some(i) = e.from else { continue };
            let (other, next) = if i == v {
                (e.to, th + e.measurement.theta)
            } else {
                (i, th - e.measurement.theta)
            };
            if !done[other] {
                search.relax(other, dv + variance[k as usize], next);
            }
        }
    }
    match done.iter().position(|d| !d) {
        Some(i) => Err(format!(
            "vertex {} is in a component with no fixed vertex and no prior",
            graph.vertices()[i].id
        )),
        None => Ok(heading),
    }
}
