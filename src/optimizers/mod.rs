//! Solving a pose graph: the options every backend takes, the summary every backend returns, and the
//! [`Backend`] trait that makes backends interchangeable.
mod chordal;
mod dogleg;
mod gauss_newton;
mod gnc;
mod initialization;
pub mod levenberg_marquardt;
mod marginals;
mod normal_equations;
pub mod odometry_scale;
mod options;
mod solve3;
mod summary;
mod trust_region;
pub mod variance_components;
pub mod variance_factors;

pub use initialization::{InitSummary, InitialGuess};
pub use levenberg_marquardt::RustBackend;
pub use marginals::Marginals;
pub use odometry_scale::{solve_estimating_scales, ScaleOptions, ScaleReport};
pub(crate) use options::MIN_GAUSS_NEWTON_MU;
pub use options::{LinearSolver, Minimizer, SolverOptions};
pub use solve3::solve3;
pub use summary::{GroupSummary, IterationLog, SolveSummary, Termination, Timings};
pub use variance_components::{
    solve_estimating_variances, solve_estimating_variances_from, VarianceOptions, VarianceReport,
};

use crate::error::{Error, Result};
use crate::graph::{PoseGraph, PoseGraph3};
pub use crate::linear::FillOrdering;
use crate::residuals::Residual;
use crate::variables::{Pose, Pose2, Pose3};
use std::time::Instant;

/// A solved graph: one pose per vertex (in vertex order) and the summary.
#[derive(Clone, Debug)]
pub struct Solution<P = Pose2> {
    /// The optimised pose of every vertex, in vertex order.
    pub poses: Vec<P>,
    /// How the solve went.
    pub summary: SolveSummary,
}

/// A solved 3-D graph.
pub type Solution3 = Solution<Pose3>;

/// The fill-reducing ordering and supernodal analysis of a gauge-fixed graph's normal equations, made
/// once per [`solve`] and shared by the initial guess and the backend (opaque).
#[derive(Clone)]
pub struct Analysis(pub(crate) crate::linear::ordering::Analysis);

impl Analysis {
    /// Analyses `graph`'s free poses under `options.ordering` (for the sparse normal Cholesky).
    fn of<P: Pose>(
        graph: &PoseGraph<P>,
        options: &SolverOptions,
    ) -> std::result::Result<Option<Analysis>, String> {
        if options.linear_solver != LinearSolver::SparseNormalCholesky {
            return Ok(None);
        }
        let (pattern, _, _) = crate::linear::BlockPattern::of_free_poses(graph);
        crate::linear::ordering::analyse(&pattern, options.ordering).map(|a| Some(Analysis(a)))
    }
}

/// An edge whose final weight (its loss's `rho'`, or GNC's weight) is below this counts as rejected
/// in the summary: DCS weighs a loop 0.1 at about 5.3 phi, Cauchy at `s = 9 a^2`.
pub const REJECTED_BELOW: f64 = 0.1;

/// A pose-graph solver. Implementations minimise the objective of [`crate::residuals`] with the
/// graph's fixed vertices held constant; [`solve`] handles the gauge and validation for them.
pub trait Backend: Sync {
    /// Short name used on the command line and in reports (`ceres`, `rust`).
    fn name(&self) -> &'static str;
    /// Minimises the objective from the graph's poses, with the graph's [`Analysis`] when [`solve`]
    /// made one (the sparse normal Cholesky's ordering), so a backend that orders the same way need
    /// not again. The graph is valid and its gauge fixed. The one method a backend implements.
    fn solve_analysed(
        &self,
        graph: &PoseGraph,
        options: &SolverOptions,
        analysis: Option<Analysis>,
    ) -> Result<Solution>;
    /// [`Backend::solve_analysed`] without an analysis: the backend orders the graph itself.
    fn solve(&self, graph: &PoseGraph, options: &SolverOptions) -> Result<Solution> {
        self.solve_analysed(graph, options, None)
    }
    /// The poses' marginal covariances at the graph's poses ([`Marginals`]). The graph is valid and its
    /// gauge fixed.
    fn marginals(&self, graph: &PoseGraph, options: &SolverOptions) -> Result<Marginals>;
    /// [`Backend::solve_analysed`] for a graph in 3-D; [`solve3`] calls it. A backend without one
    /// says so.
    fn solve3_analysed(
        &self,
        graph: &PoseGraph3,
        options: &SolverOptions,
        analysis: Option<Analysis>,
    ) -> Result<Solution3> {
        let _ = (graph, options, analysis);
        Err(Error::Options(format!(
            "the {} backend has no 3-D solver",
            self.name()
        )))
    }
}

/// The error of a backend handed a GNC loss directly: GNC is [`solve`]'s outer loop.
pub(crate) fn gnc_outside_solve(loss: crate::robust::RobustLoss) -> Error {
    Error::Options(format!(
        "{loss} is an outer loop around the backends: solve through optimizers::solve"
    ))
}

/// An option that must be a positive finite number: an options error naming it otherwise.
pub(crate) fn require_positive(what: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::Options(format!(
            "{what} must be positive, got {value}"
        )))
    }
}

/// The marginal covariances of `poses` (one per vertex, e.g. a [`solve`]'s solution) in `graph`, with
/// the gauge [`solve`] fixes, by any backend.
pub fn marginals(
    graph: &PoseGraph,
    poses: &[Pose2],
    backend: &dyn Backend,
    options: &SolverOptions,
) -> Result<Marginals> {
    options.validate()?;
    if poses.len() != graph.vertices().len() || poses.iter().any(|p| !p.is_finite()) {
        return Err(Error::Invalid(format!(
            "marginals: {} finite poses needed, one per vertex",
            graph.vertices().len()
        )));
    }
    let mut g = graph.clone();
    g.set_poses(poses);
    g.fix_gauge();
    backend.marginals(&g, options)
}

/// `sum rho(e^T Omega e)` over the edges, each with its group's loss (GNC's at the end of its
/// schedule): what a robust solve minimises, comparable between starts.
fn robust_objective<P: Residual>(g: &PoseGraph<P>, poses: &[P], options: &SolverOptions) -> f64 {
    let losses = options.robust.per_group(g);
    g.edges()
        .iter()
        .map(|e| {
            let s = crate::graph::edge_chi2(e, poses);
            losses[e.group.index()].map_or(s, |l| l.evaluate(s)[0])
        })
        .sum()
}

/// A GNC solve as a solution with its rounds counted, and its weights.
fn sol_rounds(r: gnc::GncSolve) -> (Solution, Option<Vec<f64>>) {
    let mut sol = r.solution;
    sol.summary.robust_rounds = r.rounds;
    (sol, Some(r.weights))
}

/// Every edge's final weight: GNC's where it ran, else its loss's `rho'` at its chi2 (1 without one).
fn edge_weights<P: Residual>(
    g: &PoseGraph<P>,
    poses: &[P],
    options: &SolverOptions,
    gnc: Option<&[f64]>,
) -> Vec<f64> {
    let losses = options.robust.per_group(g);
    g.edges()
        .iter()
        .enumerate()
        .map(|(k, e)| match losses[e.group.index()] {
            Some(l) if l.is_gnc() => gnc.map_or(1.0, |w| w[k]),
            Some(l) => l.weight(crate::graph::edge_chi2(e, poses)),
            None => 1.0,
        })
        .collect()
}

/// Each group's edges, loss, chi2 before and after, and edges rejected (weight below
/// [`REJECTED_BELOW`]).
fn group_summaries<P: Residual>(
    g: &PoseGraph<P>,
    poses: &[P],
    options: &SolverOptions,
    weights: &[f64],
) -> Vec<GroupSummary> {
    let losses = options.robust.per_group(g);
    let mut out: Vec<GroupSummary> = g
        .groups()
        .iter()
        .zip(&losses)
        .map(|(grp, loss)| GroupSummary {
            name: grp.name.clone(),
            kind: grp.kind.name().into(),
            loss: loss.map_or("none".into(), |l| l.to_string()),
            ..Default::default()
        })
        .collect();
    let initial = g.poses();
    for (k, e) in g.edges().iter().enumerate() {
        let s = &mut out[e.group.index()];
        s.edges += 1;
        if weights.get(k).is_some_and(|&w| w < REJECTED_BELOW) {
            s.rejected += 1;
        }
        s.initial_chi2 += crate::graph::edge_chi2(e, &initial);
        s.final_chi2 += crate::graph::edge_chi2(e, poses);
    }
    out.retain(|s| s.edges > 0);
    out
}

/// What [`solve`] and [`solve3`] learnt before the backend ran, for the summary.
pub(crate) struct Completion {
    pub(crate) initial_chi2: f64,
    pub(crate) analysis_seconds: f64,
    pub(crate) init: InitSummary,
    pub(crate) gnc_weights: Option<Vec<f64>>,
    pub(crate) gauge: Vec<u64>,
    pub(crate) warnings: Vec<String>,
}

/// Checks a backend's solution and completes its summary by one definition, whatever the backend
/// minimised internally: chi2, timings, weights, groups, gauge and warnings.
pub(crate) fn complete<P: Residual>(
    sol: &mut Solution<P>,
    g: &PoseGraph<P>,
    backend: &dyn Backend,
    options: &SolverOptions,
    c: Completion,
) -> Result<()> {
    let Completion {
        initial_chi2,
        analysis_seconds,
        init,
        gnc_weights,
        gauge,
        warnings,
    } = c;
    if sol.poses.iter().any(|p| !p.is_finite()) {
        return Err(Error::Solve {
            backend: backend.name(),
            message: "the solution has non-finite poses".into(),
        });
    }
    // chi2 is computed here, by one definition, whatever the backend minimised internally.
    sol.summary.vertices = g.vertices().len();
    sol.summary.initial_chi2 = initial_chi2;
    // The ordering and the initial guess are part of the solve.
    sol.summary.timings.preprocess_seconds += analysis_seconds;
    sol.summary.timings.solve_seconds += analysis_seconds + init.seconds;
    sol.summary.init = init;
    sol.summary.final_chi2 = g.chi2_at(&sol.poses);
    if !options.robust.is_empty() {
        sol.summary.edge_weights = edge_weights(g, &sol.poses, options, gnc_weights.as_deref());
    }
    sol.summary.groups = group_summaries(g, &sol.poses, options, &sol.summary.edge_weights);
    sol.summary.gauge_fixed = gauge;
    sol.summary.warnings.extend(warnings);
    if sol.summary.termination == Some(Termination::NoConvergence) {
        sol.summary.warnings.push(format!(
            "the solve stopped before converging ({}): the estimate may not be the optimum; allow more iterations",
            sol.summary.message.trim_end_matches('.')
        ));
    }
    Ok(())
}

/// Solves a graph with any backend: validates the options, fixes the gauge (the first vertex of every
/// component nothing anchors), warns about disconnected graphs, and checks the result is finite.
pub fn solve(
    graph: &PoseGraph,
    backend: &dyn Backend,
    options: &SolverOptions,
) -> Result<Solution> {
    let start = Instant::now();
    options.validate()?;
    if graph.vertices().is_empty() {
        return Err(Error::Invalid("the graph has no vertices".into()));
    }
    // Warned before the gauge is fixed: the components it holds are the ones in frames of their own.
    let warnings: Vec<String> = graph.components_warning().into_iter().collect();
    let mut g = graph.clone();
    let gauge = g.fix_gauge();
    let initial_chi2 = g.chi2();
    let analysis_start = Instant::now();
    let analysis = Analysis::of(&g, options).map_err(|message| Error::Solve {
        backend: backend.name(),
        message,
    })?;
    let analysis_seconds = analysis_start.elapsed().as_secs_f64();
    let (start_poses, init) =
        initialization::initial_poses(&g, options, analysis.as_ref().map(|a| &a.0)).map_err(
            |message| Error::Solve {
                backend: backend.name(),
                message: format!("initial guess {}: {message}", options.init.name()),
            },
        )?;
    let given = g.poses();
    let run = |g: &mut PoseGraph, start: &[Pose2], analysis: Option<Analysis>| {
        g.set_poses(start);
        if options.robust.has_gnc() {
            gnc::solve(g, backend, options, analysis).map(sol_rounds)
        } else {
            Ok((backend.solve_analysed(g, options, analysis)?, None))
        }
    };
    let (mut sol, mut gnc_weights) = run(&mut g, &start_poses, analysis.clone())?;
    let mut init = init;
    if options.init == InitialGuess::Auto && !options.robust.is_empty() {
        // A second start, LAGO, which false loops can bend but which finds the basin the graph's own
        // poses can miss (FR079 from its odometry under DCS): the lower robust objective wins.
        g.set_poses(&given);
        let lago_options = SolverOptions {
            init: InitialGuess::Lago,
            ..options.clone()
        };
        let lago =
            initialization::initial_poses(&g, &lago_options, analysis.as_ref().map(|a| &a.0));
        if let Ok((lago_poses, lago_init)) = lago {
            let (second, second_weights) = run(&mut g, &lago_poses, analysis)?;
            let own = robust_objective(&g, &sol.poses, options);
            let other = robust_objective(&g, &second.poses, options);
            let reason = format!(
                "two starts under robust losses, the lower robust objective kept: LAGO's solve {other:.6e}, the graph's own poses' {own:.6e}"
            );
            // LAGO's only when clearly lower: two starts that reach one optimum keep the first, on
            // every backend alike.
            if other < own * (1.0 - 1e-6) {
                let skipped = sol.summary.timings.solve_seconds;
                sol = second;
                gnc_weights = second_weights;
                init = InitSummary {
                    requested: init.requested,
                    reason,
                    seconds: init.seconds + lago_init.seconds,
                    ..lago_init
                };
                sol.summary.timings.solve_seconds += skipped;
            } else {
                sol.summary.timings.solve_seconds += second.summary.timings.solve_seconds;
                init.reason = reason;
                init.seconds += lago_init.seconds;
            }
        }
    }
    g.set_poses(&given);
    complete(
        &mut sol,
        &g,
        backend,
        options,
        Completion {
            initial_chi2,
            analysis_seconds,
            init,
            gnc_weights,
            gauge,
            warnings,
        },
    )?;
    sol.summary.timings.total_seconds = start.elapsed().as_secs_f64();
    Ok(sol)
}
