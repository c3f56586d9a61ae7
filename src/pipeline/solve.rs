//! The optimisation stage: Levenberg–Marquardt on the chosen backend, with the loops' robust loss, and
//! beyond the paper the odometry scales and the variance components when asked for.
use crate::config::{Config, StartProtocol};
use crate::error::Result;
use crate::graph::PoseGraph;
use crate::motion::Track;
use crate::optimizers::{
    self, ScaleOptions, ScaleReport, Solution, SolverOptions, VarianceOptions, VarianceReport,
};
use crate::robust::RobustPolicy;
use crate::variables::Pose2;

/// The solve's outcome.
pub(super) struct Solved {
    pub solution: Solution,
    /// The graph solved last: reweighted by the variance factors or its odometry rescaled, if asked for.
    pub graph: PoseGraph,
    pub variances: Option<VarianceReport>,
    pub scales: Option<ScaleReport>,
}

/// Solves the graph: odometry scales first (they change the odometry), then variance components on the
/// rescaled graph, or a plain solve.
pub(super) fn solve(
    graph: PoseGraph,
    odometry_edges: &[std::ops::Range<usize>],
    cfg: &Config,
    warnings: &mut Vec<String>,
) -> Result<Solved> {
    let backend = optimizers::backend_by_name(&cfg.solver.backend)?;
    let solver_options = SolverOptions {
        max_iterations: cfg.solver.max_iterations,
        threads: cfg.solver.threads,
        ordering: cfg.solver.ordering,
        robust: cfg
            .loop_loss()
            .map(RobustPolicy::on_loops)
            .unwrap_or_default(),
        ..Default::default()
    };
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
                .map(|g| g.kind.name())
                .collect();
            warnings.push(format!(
                "solver.estimate_variances: {} keep their learned variances because they have a robust loss (set solver.loop_loss = {{loss = \"none\"}} to estimate them)",
                names.join(", ")
            ));
        }
        (solution, graph, Some(report))
    };
    warnings.extend(solution.summary.warnings.iter().cloned());
    Ok(Solved {
        solution,
        graph,
        variances,
        scales,
    })
}

/// The solved poses of each track's nodes.
pub(super) fn per_track(
    tracks: &[Track],
    first_vertex: &[usize],
    solution: &Solution,
) -> Vec<Vec<Pose2>> {
    tracks
        .iter()
        .zip(first_vertex)
        .map(|(tr, &v)| solution.poses[v..v + tr.nodes.len()].to_vec())
        .collect()
}
