//! The optimisation stage: Levenberg–Marquardt on the chosen backend, with the loops' robust loss, and
//! beyond the paper the odometry scales and the variance components when asked for.
use super::diagnostics::Diagnostics;
use super::result::Solve;
use crate::config::EdgeGroup;
use crate::config::{Config, StartProtocol};
use crate::error::Result;
use crate::stages::graph::BuiltGraph;
use crate::stages::motion::Track;
use rfslam_graph::optimizers::{self, Marginals, ScaleOptions, SolverOptions, VarianceOptions};
use rfslam_graph::variables::Pose2;

/// The backend's options as `cfg` sets them: its iterations, threads and ordering, and the loop loss
/// on the loop-like groups.
pub fn solver_options(cfg: &Config) -> SolverOptions {
    SolverOptions {
        max_iterations: cfg.solver.max_iterations,
        minimizer: cfg.solver.minimizer,
        init: cfg.solver.init,
        threads: cfg.solver.threads,
        ordering: cfg.solver.ordering,
        robust: cfg
            .loop_loss()
            .map(EdgeGroup::loop_policy)
            .unwrap_or_default(),
        ..Default::default()
    }
}

/// Solves the graph: odometry scales first (they change the odometry), then variance components on the
/// rescaled graph, or a plain solve.
pub(super) fn solve(built: BuiltGraph, cfg: &Config, warnings: &mut Diagnostics) -> Result<Solve> {
    let BuiltGraph {
        graph,
        first_vertex,
        links,
        odometry_edges,
        ..
    } = built;
    let odometry_edges = odometry_edges.as_slice();
    let backend = rfslam_graph::backends::by_name(&cfg.solver.backend)?;
    let solver_options = solver_options(cfg);
    let (scaled, graph, scales) = if cfg.motion.estimate_scale {
        let sopts = ScaleOptions {
            sigma: cfg.motion.scale_sigma,
            // Anchors measure positions; otherwise the loops cannot tell all tracks' common scale.
            mean_fixed: cfg.start.protocol != StartProtocol::Anchored,
            ..Default::default()
        };
        let (solution, graph, report) = optimizers::solve_estimating_scales(
            &graph,
            odometry_edges,
            backend.as_ref(),
            &solver_options,
            &sopts,
        )?;
        (Some(solution), graph, Some(report))
    } else {
        (None, graph, None)
    };
    let groups = cfg.variance_groups();
    let (solution, graph, variances) = if groups.is_empty() {
        let solution = match scaled {
            Some(s) => s,
            None => optimizers::solve(&graph, backend.as_ref(), &solver_options)?,
        };
        (solution, graph, None)
    } else {
        // The scale stage's last solve is the rescaled graph's solve from its poses: reused.
        let vopts = VarianceOptions {
            groups,
            ..Default::default()
        };
        let (solution, graph, report) = optimizers::solve_estimating_variances_from(
            &graph,
            scaled,
            backend.as_ref(),
            &solver_options,
            &vopts,
        )?;
        if !report.skipped_robust.is_empty() {
            let names: Vec<&str> = report
                .skipped_robust
                .iter()
                .map(|g| g.group.as_str())
                .collect();
            warnings.push(format!(
                "solver.estimate_variances: {} keep their learned variances because they have a robust loss (set solver.loop_loss = {{loss = \"none\"}} to estimate them)",
                names.join(", ")
            ));
        }
        (solution, graph, Some(report))
    };
    warnings.extend(solution.summary.warnings.iter().cloned());
    if solution.summary.termination == Some(optimizers::Termination::NoConvergence) {
        warnings.push("the solve stopped at solver.max_iterations: raise it to converge");
    }
    let marginals = if cfg.solver.marginals {
        Some(optimizers::marginals(
            &graph,
            &solution.poses,
            backend.as_ref(),
            &solver_options,
        )?)
    } else {
        None
    };
    Ok(Solve {
        graph,
        first_vertex,
        links,
        solution,
        variances,
        scales,
        marginals,
    })
}

/// Each track's nodes' position covariances `[xx, xy, yy]` (m^2; zero for the gauge, held fixed), each
/// walk's turned and stretched as the walk refit moved it (`moves`, one per track).
pub(super) fn per_track_covariances(
    tracks: &[Track],
    first_vertex: &[usize],
    marginals: &Marginals,
    moves: Option<&[crate::stages::walkfit::WalkMove]>,
) -> Vec<Vec<[f64; 3]>> {
    tracks
        .iter()
        .zip(first_vertex)
        .enumerate()
        .map(|(t, (tr, &v))| {
            let (sin, cos) = moves.map_or(0.0, |m| m[t].rotation).sin_cos();
            let s2 = moves.map_or(1.0, |m| m[t].scale).powi(2);
            (v..v + tr.nodes.len())
                .map(|k| {
                    let Some([a, b, c]) = marginals.position(k) else {
                        return [0.0; 3];
                    };
                    // s^2 R C R^T
                    let xx = cos * cos * a - 2.0 * sin * cos * b + sin * sin * c;
                    let xy = sin * cos * (a - c) + (cos * cos - sin * sin) * b;
                    let yy = sin * sin * a + 2.0 * sin * cos * b + cos * cos * c;
                    [s2 * xx, s2 * xy, s2 * yy]
                })
                .collect()
        })
        .collect()
}

/// How sure the solve is of the nodes' positions (`solver.marginals`): each node's 1-sigma semi-major
/// axis (the square root of its position covariance's largest eigenvalue), m, over the nodes not held
/// fixed.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct Uncertainty {
    /// Median of the nodes' 1-sigma semi-major axes, m.
    pub median_sigma: f64,
    /// Their 90th percentile (nearest rank), m.
    pub p90_sigma: f64,
    /// The largest, m.
    pub max_sigma: f64,
    /// Time taken to compute the marginals, s.
    pub seconds: f64,
}

impl Uncertainty {
    /// The summary of per-track position covariances `[xx, xy, yy]` (m^2), computed in `seconds`;
    /// `None` when every covariance is zero (all nodes held fixed).
    pub fn of(covariances: &[Vec<[f64; 3]>], seconds: f64) -> Option<Uncertainty> {
        let mut sigma: Vec<f64> = covariances
            .iter()
            .flatten()
            .filter(|c| c.iter().any(|v| *v != 0.0))
            .map(|&[a, b, c]| {
                let l = 0.5 * (a + c) + (0.25 * (a - c).powi(2) + b * b).sqrt();
                l.max(0.0).sqrt()
            })
            .collect();
        if sigma.is_empty() {
            return None;
        }
        sigma.sort_by(f64::total_cmp);
        let at = |q: f64| sigma[((sigma.len() - 1) as f64 * q).round() as usize];
        Some(Uncertainty {
            median_sigma: at(0.5),
            p90_sigma: at(0.9),
            max_sigma: at(1.0),
            seconds,
        })
    }

    /// The summary as one line of the report.
    pub fn summary_line(&self) -> String {
        format!(
            "marginals: position 1-sigma (semi-major axis) median {:.2} m, p90 {:.2} m, max {:.2} m ({:.3} s); written as cov_xx, cov_xy, cov_yy",
            self.median_sigma, self.p90_sigma, self.max_sigma, self.seconds
        )
    }
}

/// The solved poses of each track's nodes.
pub(super) fn per_track(tracks: &[Track], solved: &Solve) -> Vec<Vec<Pose2>> {
    let poses = &solved.solution.poses;
    tracks
        .iter()
        .zip(&solved.first_vertex)
        .map(|(tr, &v)| poses[v..v + tr.nodes.len()].to_vec())
        .collect()
}
