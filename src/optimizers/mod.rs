//! Solving a pose graph: the options every backend takes, the summary every backend returns, and the
//! [`Backend`] trait that makes backends interchangeable.
mod chordal;
mod complete;
mod dogleg;
mod gauss_newton;
mod gnc;
mod initialization;
pub mod levenberg_marquardt;
mod marginals;
mod normal_equations;
pub mod odometry_scale;
mod options;
mod plain_first;
mod solve;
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
pub use options::{LinearSolver, Minimizer, SolverOptions, MAX_ITERATIONS, MAX_THREADS};
pub use solve::solve;
pub use solve3::solve3;
pub use summary::{
    GroupSummary, IterationLog, LeftOut, PlainFirst, SolveSummary, Termination, Timings,
};
pub use variance_components::{
    solve_estimating_variances, solve_estimating_variances_from, VarianceOptions, VarianceReport,
};

use crate::error::{Error, Result};
use crate::graph::{PoseGraph, PoseGraph3};
pub use crate::linear::FillOrdering;
use crate::variables::{Pose, Pose2, Pose3};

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

/// The fill-reducing ordering and symbolic analysis of a gauge-fixed graph's normal equations, made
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
